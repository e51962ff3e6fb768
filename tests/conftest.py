"""Test configuration: headless matplotlib, shared fixtures."""

import matplotlib

matplotlib.use("Agg")
