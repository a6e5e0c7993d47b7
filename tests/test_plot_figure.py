"""``wary plot``'s figure: what it draws is where it should be (pixels of the rendered image)."""

from __future__ import annotations

import numpy as np
import pytest
from wary.controller.planning.figure import plot_scene, scene_figure

NOMINAL = np.column_stack([np.linspace(0.0, 0.1, 21), np.zeros(21)])  # short: the field's cost grows with it
_X = np.linspace(0.0, 0.1, 201)
PLANNED = np.column_stack([_X, 0.025 * np.sin(np.pi * _X / 0.1)])
CAT = np.array([0.05, -0.03])
CHAIR = np.array([0.08, 0.04])


def render(**changes):
    """The figure of a two-obstacle scene as an RGB array, and a function from data points (m) to pixels."""
    import matplotlib.pyplot as plt

    scene = {"nominal": NOMINAL, "Q": np.eye(2) * 1e4,
             "terms": [(50.0, np.eye(2) / 0.015**2, CAT), (20.0, np.eye(2) / 0.01**2, CHAIR)],
             "obstacles": [("cat", CAT), ("chair", CHAIR)], "planned": PLANNED, **changes}
    fig = scene_figure(**scene)
    fig.canvas.draw()
    img = np.asarray(fig.canvas.buffer_rgba())[:, :, :3].astype(int)
    to_display = fig.axes[0].transData.frozen()  # as drawn (closing the figure may change the live one)
    height = img.shape[0]

    def pixel(points: np.ndarray) -> np.ndarray:
        xy = to_display.transform(np.atleast_2d(points))
        return np.column_stack([height - xy[:, 1], xy[:, 0]]).round().astype(int)  # (row, col)

    plt.close(fig)
    return img, pixel


def colour_at(img, rc) -> np.ndarray:
    return img[rc[:, 0], rc[:, 1]]


def near(colours: np.ndarray, rgb, tol: int = 40) -> np.ndarray:
    return np.all(np.abs(colours - np.array(rgb)) <= tol, axis=1)


@pytest.fixture(scope="module")
def drawn():
    return render()


def test_the_nominal_the_plan_and_each_obstacle_are_drawn_where_they_are(drawn):
    img, pixel = drawn
    # the thick green nominal, away from the plan and the markers
    on_nominal = NOMINAL[[2, 4, 6, 14, 18]]
    assert near(colour_at(img, pixel(on_nominal)), (0, 128, 0)).all(), colour_at(img, pixel(on_nominal))
    # the black dashed plan: most of its samples (the dashes, not the gaps) are black
    inner = PLANNED[30:171:3]
    dark = near(colour_at(img, pixel(inner)), (0, 0, 0), tol=60)
    assert 0.4 <= dark.mean() < 1.0, dark.mean()
    # each obstacle's white dot at its centre, its name beside it
    assert near(colour_at(img, pixel(np.array([CAT, CHAIR]))), (255, 255, 255), tol=10).all()


def test_what_is_not_drawn_is_not_there():
    # the same scene without the plan and with the cat moved: no black along the old plan, no white dot
    # where the cat was, a white dot where it is now
    moved = np.array([0.02, -0.03])
    img, pixel = render(planned=None, obstacles=[("cat", moved), ("chair", CHAIR)],
                        terms=[(50.0, np.eye(2) / 0.015**2, moved), (20.0, np.eye(2) / 0.01**2, CHAIR)])
    assert not near(colour_at(img, pixel(PLANNED[30:171:3])), (0, 0, 0), tol=60).any()
    assert not near(colour_at(img, pixel(CAT[None])), (255, 255, 255), tol=10).any()
    assert near(colour_at(img, pixel(moved[None])), (255, 255, 255), tol=10).all()


def test_the_field_is_low_at_a_repelling_obstacle_and_high_on_the_nominal(drawn):
    # jet colour map: blue for the lowest reward (just below the cat's dot, off the nominal), red highest
    img, pixel = drawn
    beside_cat = colour_at(img, pixel(CAT[None] + np.array([0.0, -0.006])))[0]
    on_path = colour_at(img, pixel(np.array([[0.02, 0.004]])))[0]
    assert beside_cat[2] > beside_cat[0] + 60, beside_cat  # blue-ish
    assert on_path[0] > on_path[2] + 60, on_path  # red-ish


def test_plot_scene_writes_the_png_it_drew(tmp_path):
    # in 3-D: the slice at the start's height, the x-y projection of the paths
    import matplotlib.image

    nominal = np.column_stack([NOMINAL, np.full(len(NOMINAL), -0.15)])
    cat = np.append(CAT, -0.15)
    out = plot_scene(tmp_path / "sub" / "f.png", nominal=nominal, Q=np.eye(3) * 1e4,
                     terms=[(50.0, np.eye(3) / 0.015**2, cat)], obstacles=[("cat", cat)])
    png = matplotlib.image.imread(out)
    assert png.shape[:2] == (round(5.6 * 110), round(6.4 * 110)) and not list(tmp_path.glob("sub/.*tmp*"))
