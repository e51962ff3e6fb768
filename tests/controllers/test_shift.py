"""The shift of a plan: an index shift on whole intervals, interpolation between, the tail held."""

import numpy as np

from ocpkit.controllers.shift import shift_map


def test_shift_by_whole_intervals_is_an_index_shift_with_the_tail_held():
    fam = np.array(["x"] * 5 + ["u"] * 4 + ["x0"])
    tau = np.concatenate([np.linspace(0, 1, 5), np.linspace(0, 0.75, 4), [0.0]])
    vals = np.concatenate([np.arange(5.0), 10 + np.arange(4.0), [99.0]])
    out = shift_map(fam, tau, 0.25)(vals)
    np.testing.assert_array_equal(out, [1, 2, 3, 4, 4, 11, 12, 13, 13, 99])
    np.testing.assert_array_equal(shift_map(fam, tau, 0.0)(vals), vals)


def test_shift_between_nodes_interpolates():
    fam = np.array(["x"] * 5)
    tau = np.linspace(0, 1, 5)
    out = shift_map(fam, tau, 0.125)(np.arange(5.0) ** 2)
    np.testing.assert_allclose(out, [0.5, 2.5, 6.5, 12.5, 16.0])
    # Round-off on the node times takes the node itself.
    np.testing.assert_array_equal(shift_map(fam, tau, 0.25 - 1e-15)(np.arange(5.0)),
                                  [1, 2, 3, 4, 4])
