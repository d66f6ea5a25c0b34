"""Pixels of a saved map: how many have the track's colour (leeway's first track colour)."""
import matplotlib.image as mpimg
import numpy as np

from leeway_gcs.mapview import TRACK


def track_pixels(path, tol=0.05):
    img = mpimg.imread(str(path))[..., :3]
    assert img.size > 0
    return int(np.all(np.abs(img - np.array(TRACK)) < tol, axis=-1).sum())
