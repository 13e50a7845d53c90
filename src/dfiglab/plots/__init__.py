"""Plotting (matplotlib only). Computation never imports this package; each module here
takes computed results and returns a ``matplotlib.figure.Figure``."""

import matplotlib

matplotlib.use("Agg")
