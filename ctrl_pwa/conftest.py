"""Doctest configuration: headless matplotlib."""

import matplotlib

matplotlib.use("Agg")
