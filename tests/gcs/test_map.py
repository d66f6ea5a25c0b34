"""The map view on a small map document: the saved PNG shows the track only once there is
one, and the predicted end cell where the decision says."""
from pngcheck import track_pixels
from test_state import DAEMON, VEHICLE, Feeder, decision, heartbeat, position, small_map, text

from leeway_gcs.mapview import PREDICTED, MapView, nice_step
from leeway_gcs.state import GcsState


def test_the_png_shows_the_track_once_flown(tmp_path):
    m = small_map()
    s = GcsState(m)
    view = MapView(m)
    view.update(s)
    view.save(str(tmp_path / "empty.png"))
    # Only the legend's sample line has the track's colour before the flight.
    empty = track_pixels(tmp_path / "empty.png")
    assert empty < 250
    feed = Feeder(s)
    feed(VEHICLE, heartbeat())
    feed(DAEMON, text("flying"))
    for k in range(20):
        feed(VEHICLE, position(1000 * k, 35.0 - 1.5 * k, 5.0 + 1.5 * k))
    decision(feed, 20000, 1, [1, 2, 0, 0])
    view.update(s)
    view.save(str(tmp_path / "flown.png"))
    assert track_pixels(tmp_path / "flown.png") > empty + 300
    # The predicted end (10 m north of the measured point) is drawn in its colour.
    import matplotlib.image as mpimg
    import numpy as np

    img = mpimg.imread(str(tmp_path / "flown.png"))[..., :3]
    assert np.all(np.abs(img - np.array(PREDICTED)) < 0.05, axis=-1).sum() > 50
    assert not list(tmp_path.glob(".map-*")), "a temporary file was left behind"


def test_contour_steps_are_leeways():
    assert nice_step(40.0, 10.0) == 5.0
    assert nice_step(70.0, 10.0) == 5.0
    assert abs(nice_step(1.0, 10.0) - 0.1) < 1e-12
    assert nice_step(25.0, 10.0) == 2.0
    assert nice_step(0.0, 10.0) == 1.0
