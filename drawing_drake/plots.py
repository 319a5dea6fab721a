"""Figures for reports: drawn headless, written atomically."""

import io

from drawing_drake.files import atomic_write_bytes


def new_figure(**kwargs):
    """A matplotlib figure on the headless Agg backend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt.figure(**kwargs)


def figure_png(figure) -> bytes:
    """``figure`` as PNG bytes; the figure is closed."""
    import matplotlib.pyplot as plt

    buffer = io.BytesIO()
    figure.tight_layout()
    figure.savefig(buffer, format="png")
    plt.close(figure)
    return buffer.getvalue()


def save_figure(figure, path) -> None:
    """Write ``figure`` as PNG to ``path`` atomically, and close it."""
    atomic_write_bytes(path, figure_png(figure))
