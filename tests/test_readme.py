"""The README's Python code blocks run, and print what their comments say (as dymos tests
its own README).

Each block runs on its own, in a fresh namespace, unless its first line is
``# continues the block above``: it then runs in the namespace of the block before it.
A ``print(...)`` line's trailing comment states what it prints, up to the first ``;``
(what follows is prose) or ``...`` (the rest is left unchecked): its numbers must appear in
that order at the start of the printed line's numbers, each within one unit of the
comment's last digit, and its words must appear in the printed line in that order.
"""

import builtins
import io
import math
import re
import sys
from pathlib import Path

import matplotlib
import pytest

matplotlib.use("Agg")

README = Path(__file__).resolve().parents[1] / "README.md"
CONTINUES = "# continues the block above"
_NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")
_WORD = re.compile(r"[A-Za-z_][A-Za-z_]*")


def python_blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)


def expectations(block: str) -> dict[int, str]:
    """Line number (1-based) -> what the comment says that line's print shows."""
    out = {}
    for i, line in enumerate(block.splitlines(), start=1):
        m = re.match(r"\s*print\(.*\)\s+#\s*(.+)$", line)
        if m:
            out[i] = m.group(1).split(";")[0].split("...")[0].strip()
    return out


def _unit(token: str) -> float:
    """One unit of a number token's last digit: 0.01 for '14.65', 1e-8 for '5.0e-07'."""
    mantissa, _, exponent = token.lower().partition("e")
    decimals = len(mantissa.split(".")[1]) if "." in mantissa else 0
    return 10.0 ** (-decimals + (int(exponent) if exponent else 0))


def check_printed(expected: str, printed: str) -> None:
    """`printed` shows the numbers and words of `expected` (see the module docstring)."""
    want = _NUMBER.findall(expected)
    got = [float(x) for x in _NUMBER.findall(printed)]
    assert len(got) >= len(want), f"expected numbers {want} in {printed!r}"
    for token, value in zip(want, got):
        assert math.isfinite(value), printed
        assert abs(value - float(token)) <= _unit(token) * (1 + 1e-9), (
            f"{value} is not {token} (+- {_unit(token):g}) in {printed!r}")
    rest = printed
    for word in _WORD.findall(_NUMBER.sub(" ", expected)):
        where = rest.find(word)
        assert where >= 0, f"word {word!r} of {expected!r} not in {printed!r} (in order)"
        rest = rest[where + len(word):]


def run_blocks(blocks: list[str]) -> list[tuple[dict, dict[int, list[str]]]]:
    """Run each block (fresh or continued namespace); return its namespace and prints."""
    results = []
    namespace: dict = {}
    for block in blocks:
        if not block.startswith(CONTINUES):
            namespace = {}
        printed: dict[int, list[str]] = {}

        def recording_print(*args, sep=" ", end="\n", file=None, flush=False, _p=printed):
            if file is not None and file is not sys.stdout:
                return builtins.print(*args, sep=sep, end=end, file=file, flush=flush)
            buffer = io.StringIO()
            builtins.print(*args, sep=sep, end=end, file=buffer)
            frame = sys._getframe(1)
            if frame.f_code.co_filename == str(README):
                _p.setdefault(frame.f_lineno, []).append(buffer.getvalue())

        namespace["print"] = recording_print
        exec(compile(block, str(README), "exec"), namespace)  # noqa: S102
        results.append((namespace, printed))
    return results


def test_check_printed_rules():
    check_printed("Solution(success, tf=14.652, cost=19.072902, N=50",
                  "Solution(success, tf=14.652, cost=19.072902, N=50, iterations=14)")
    check_printed("[0.9774 0.1166 -0.0043]", "[ 0.97743361  0.11656908 -0.00431995]")
    check_printed("5.0e-07", "4.97e-07")
    for expected, printed in [("14.6520", "14.6540"), ("5.0e-07", "6.1e-07"),
                              ("False Infeasible", "True Infeasible"), ("1.0", "nan")]:
        with pytest.raises(AssertionError):
            check_printed(expected, printed)


def test_readme_blocks_run_on_their_own_and_print_what_they_say(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # blocks that save figures save them here
    blocks = python_blocks()
    assert len(blocks) >= 6
    results = run_blocks(blocks)
    checked = 0
    for block, (_, printed) in zip(blocks, results):
        for line, expected in expectations(block).items():
            assert line in printed, f"the print on line {line} of block {block[:60]!r} did not run"
            (text,) = printed[line]
            check_printed(expected, text.strip())
            checked += 1
    assert checked >= 10
    first = results[0][0]
    assert abs(first["sol"].tf - 14.6520) < 1e-3 and abs(first["sol10"].tf - 14.4681) < 1e-3
    assert any(r[0].get("dc") is not None and r[0]["dc"].success for r in results)
    assert (tmp_path / "p1_paths.png").stat().st_size > 10_000


def test_docs_front_page_block_prints_what_it_says():
    front = README.parent / "docs" / "index.md"
    (block,) = re.findall(r"```python\n(.*?)```", front.read_text(), flags=re.S)
    code = compile(block, str(front), "exec")
    printed: list[str] = []
    namespace = {"print": lambda *a, **k: printed.append(" ".join(map(str, a)))}
    exec(code, namespace)  # noqa: S102
    ((_, expected),) = expectations(block).items()
    check_printed(expected, printed[0])


def test_every_print_in_the_readme_says_what_it_prints():
    for block in python_blocks():
        for line in block.splitlines():
            if re.match(r"\s*print\(", line):
                assert re.search(r"\)\s+#\s*\S", line), f"no expected output in: {line.strip()}"


def test_only_marked_blocks_share_names():
    blocks = python_blocks()
    assert sum(b.startswith(CONTINUES) for b in blocks) >= 1
    # A block that does not continue the one before it runs in a namespace of its own: it
    # cannot lean on a name from an earlier block (run_blocks starts it afresh).
    (ns, _), = run_blocks([blocks[1]])
    assert "sol" not in ns and "ocp" not in ns


def test_quick_start_is_two_commands_and_ci_runs_the_second():
    text = README.read_text()
    quick = re.search(r"## Quick start.*?```bash\n(.*?)```", text, flags=re.S).group(1)
    commands = [line for line in quick.splitlines() if line.strip()]
    assert len(commands) == 2
    ci = (README.parent / ".ci" / "run").read_text()
    assert commands[1].strip() in ci
