"""matplotlib's pyplot on the file-only Agg backend, for every module that draws a figure."""
from __future__ import annotations


def agg_pyplot():
    """matplotlib.pyplot on the Agg backend (imported late: most commands never plot)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt
