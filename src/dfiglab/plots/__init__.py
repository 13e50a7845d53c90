"""Plotting (matplotlib only). Computation never imports this package; each module here
takes computed results and returns a ``matplotlib.figure.Figure``.

No backend is selected on import (no ``matplotlib.use``) and pyplot is never imported: a bare
:class:`matplotlib.figure.Figure` renders with the Agg canvas when saved, whatever backend
the user's session has chosen.
"""
