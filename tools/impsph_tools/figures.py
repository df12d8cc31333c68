"""Saving the studies' figures: one layout pass, one resolution, the figure closed."""
import os

DPI = 130


def save(plt, fig, out, name, rect=None):
    """Lays fig out (within rect, if given), writes it to out/name and closes it; returns the path."""
    fig.tight_layout(**({"rect": rect} if rect else {}))
    path = os.path.join(out, name)
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path
