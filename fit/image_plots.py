"""The picture of an image fit: target | fitted render | difference, and the loss curve."""
from __future__ import annotations

import numpy as np


def plot_image_fit(path, target, fitted, history, title=""):
    """Write a PNG. Images are linear H x W x 3, shown sRGB-encoded at one exposure (the
    target's 99.5th percentile to 0.9); the difference is |fitted - target| in luminance,
    on its own scale."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .plots import _display   # one tone map for every fit picture

    shown = _display([target, fitted])
    diff = np.abs(fitted - target) @ np.array([0.2126, 0.7152, 0.0722])
    fig, axes = plt.subplots(1, 4, figsize=(14, 3.6), gridspec_kw={"width_ratios": [1, 1, 1.2, 1.6]})
    for ax, image, label in zip(axes[:2], shown, ("target", "fitted")):
        ax.imshow(image)
        ax.set_title(label, fontsize=9)
        ax.axis("off")
    im = axes[2].imshow(diff, cmap="magma")
    axes[2].set_title("|fitted - target| (luminance)", fontsize=9)
    axes[2].axis("off")
    fig.colorbar(im, ax=axes[2], fraction=0.046)
    axes[3].semilogy(np.arange(1, len(history) + 1), history)
    axes[3].set_xlabel("Adam step")
    axes[3].set_ylabel("loss (per step, noisy)")
    axes[3].set_title("loss", fontsize=9)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
