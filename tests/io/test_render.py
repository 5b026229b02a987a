"""vikpath/io/render.py: the bare picture pixel for pixel on a hand-made grid,
``render_plan`` (markers, path line, waypoints, the overview of a big map,
legend and scale bar), the file format by suffix, the refusals, and
``vikpath plan --render`` end to end."""

import json

import numpy as np
import pytest
from PIL import Image
from support import assert_bad_input, run

from vikpath.core.errors import InputError
from vikpath.io.render import (
    FOOTER_BACKGROUND,
    FOOTER_TEXT,
    GOAL_COLOUR,
    HIDDEN_OBSTACLE_COLOUR,
    INFERRED_OBSTACLE_COLOUR,
    MARKER_RADIUS,
    MAX_FREE_GREY,
    OUTLINE_COLOUR,
    PATH_COLOUR,
    START_COLOUR,
    UNKNOWN_COLOUR,
    UNKNOWN_P_COLOUR,
    WAYPOINT_COLOUR,
    nice_scale,
    plan_scale,
    render_format,
    render_path,
    render_plan,
    save_render,
    scale_label,
)

WHITE = (255, 255, 255)

# A 4x3 grid (x = column, y = row): a wall at x = 1 in rows 0-1; the path goes under it.
OCC = np.array([[0, 1, 0, 0],
                [0, 1, 0, 0],
                [0, 0, 0, 0]], dtype=np.uint8)
P = np.array([[0.0, 1.0, 0.2, 0.1],
              [0.0, 1.0, 0.3, 0.5],
              [0.0, 0.6, 0.0, 0.25]])
PATH = np.array([(0, 0), (0, 1), (0, 2), (1, 2), (2, 2), (2, 1), (2, 0), (3, 0)])
START, GOAL = (0, 0), (3, 0)


def grey(p):
    return (round(p * MAX_FREE_GREY),) * 3


def expected_cells():
    """The colour of each cell of the tiny grid, written out by hand."""
    red, cyan, yellow = PATH_COLOUR, START_COLOUR, GOAL_COLOUR
    return np.array([[cyan, WHITE, red, yellow],
                     [red, WHITE, red, grey(0.5)],
                     [red, red, red, grey(0.25)]], dtype=np.uint8)


def colour_mask(image, colour):
    return (np.asarray(image)[..., :3] == np.array(colour, dtype=np.uint8)).all(axis=-1)


def dilate(mask, radius):
    """``mask`` grown by ``radius`` pixels (a square), by shifted ors."""
    out = np.zeros_like(mask)
    h, w = mask.shape
    padded = np.pad(mask, radius)
    for dy in range(2 * radius + 1):
        for dx in range(2 * radius + 1):
            out |= padded[dy:dy + h, dx:dx + w]
    return out


# --- the bare picture, pixel for pixel ------------------------------------------------------

def test_render_path_is_the_cells_colours_repeated():
    image = render_path(OCC, P, PATH, START, GOAL, scale=3)
    expected = np.repeat(np.repeat(expected_cells(), 3, axis=0), 3, axis=1)
    assert image.dtype == np.uint8 and image.shape == (9, 12, 3)
    np.testing.assert_array_equal(image, expected)


def test_partly_observed_cells():
    visible = np.ones_like(OCC)
    visible[:, 3] = 0  # column 3 unknown; (3, 1) also holds an obstacle, hidden
    occupancy = OCC.copy()
    occupancy[1, 3] = 1
    inferred = np.zeros(OCC.shape, dtype=bool)
    inferred[2, 3] = True
    image = render_path(occupancy, P, None, START, (0, 2), scale=1, visible=visible, inferred=inferred)
    unknown = np.round(np.array(UNKNOWN_COLOUR) + 0.1 * np.array(UNKNOWN_P_COLOUR))
    assert tuple(image[0, 3]) == tuple(unknown.astype(int))
    assert tuple(image[1, 3]) == HIDDEN_OBSTACLE_COLOUR
    assert tuple(image[2, 3]) == INFERRED_OBSTACLE_COLOUR
    assert tuple(image[0, 2]) == grey(0.2)  # observed free cells keep the grey


# --- render_plan on small maps: the same picture, plus what the legend says ------------------

def test_render_plan_of_a_small_map_is_the_bare_picture_on_top():
    bare = render_path(OCC, P, PATH, START, GOAL, scale=16)
    plain = render_plan(OCC, P, PATH, START, GOAL, scale=16, legend=False)
    np.testing.assert_array_equal(plain, bare)
    framed = render_plan(OCC, P, PATH, START, GOAL, scale=16)
    height, width = bare.shape[:2]
    np.testing.assert_array_equal(framed[:height, :width], bare)
    assert framed.shape[1] == 256 and framed.shape[0] > height  # the legend's least width, a strip below
    assert colour_mask(framed[:height, width:], FOOTER_BACKGROUND).all()


def test_default_scale_keeps_the_figures_pixels_a_cell():
    assert plan_scale((64, 64)) == (8, 1)
    assert plan_scale((6, 8)) == (64, 1)
    assert plan_scale((1504, 1536)) == (1, 1)
    assert plan_scale((4100, 300)) == (1, 3)
    assert plan_scale((600, 600), max_side=250) == (1, 3)
    image = render_plan(OCC, P, PATH, START, GOAL, legend=False)
    assert image.shape == (3 * 128, 4 * 128, 3)  # 512 // 4 pixels a cell, as render_path


def test_small_cells_get_disc_markers_and_a_path_line():
    """At 2 pixels a cell the start and goal are discs of MARKER_RADIUS
    pixels with a dark outline, centred on their cells, and the path a line."""
    image = render_plan(OCC, P, PATH, START, GOAL, scale=2, legend=False)
    assert image.shape == (6, 8, 3)
    big = np.zeros((40, 40), dtype=np.uint8)
    path = np.array([(x, 20) for x in range(5, 36)])
    image = render_plan(big, np.zeros(big.shape), path, (5, 20), (35, 20), scale=2, legend=False)
    for (x, y), colour in (((5, 20), START_COLOUR), ((35, 20), GOAL_COLOUR)):
        cx, cy = 2 * x + 0.5, 2 * y + 0.5  # the cell's centre in pixels
        disc = colour_mask(image, colour)
        rows, cols = np.nonzero(disc)
        assert abs(rows.mean() - cy) < 1 and abs(cols.mean() - cx) < 1
        assert 2 * (MARKER_RADIUS - 3) <= np.ptp(rows) + 1 <= 2 * MARKER_RADIUS + 1
        assert colour_mask(image[round(cy) - MARKER_RADIUS - 1:round(cy) + MARKER_RADIUS + 2,
                                 round(cx) - MARKER_RADIUS - 1:round(cx) + MARKER_RADIUS + 2], OUTLINE_COLOUR).any()
    line = colour_mask(image, PATH_COLOUR)[:, 40]  # half way along the path: a line 3 pixels wide
    assert 3 <= line.sum() <= 4 and line[40]


def test_waypoints_are_a_green_line_with_dots():
    waypoints = np.array([(0.0, 0.0), (0.0, 2.0), (2.0, 2.0), (2.0, 0.0), (3.0, 0.0)])
    without = render_plan(OCC, P, PATH, START, GOAL, scale=16, legend=False)
    with_them = render_plan(OCC, P, PATH, START, GOAL, waypoints=waypoints, scale=16, legend=False)
    assert not colour_mask(without, WAYPOINT_COLOUR).any()
    green = colour_mask(with_them, WAYPOINT_COLOUR)
    for x, y in [(0, 2), (2, 2), (2, 0)]:  # the corners: a dot at each cell's centre
        assert green[y * 16 + 8, x * 16 + 8], (x, y)
    assert green[2 * 16 + 8, 16 + 8]  # the line between (0, 2) and (2, 2)
    assert colour_mask(with_them, PATH_COLOUR).sum() > green.sum()  # the path still shows round it
    # the start and goal cells are drawn last, over the waypoints' ends
    assert colour_mask(with_them[:16, :16], START_COLOUR).all()
    assert colour_mask(with_them[:16, 48:], GOAL_COLOUR).all()


# --- big maps --------------------------------------------------------------------------------

def walk(side, steps, seed):
    """An 8-connected random walk from near one corner towards the other."""
    rng = np.random.default_rng(seed)
    x, y = 20, 20
    cells = [(x, y)]
    for _ in range(steps):
        x = int(np.clip(x + rng.choice([-1, 0, 1, 1]), 0, side - 1))
        y = int(np.clip(y + rng.choice([-1, 0, 1, 1]), 0, side - 1))
        if (x, y) != cells[-1]:
            cells.append((x, y))
    return np.array(cells)


@pytest.fixture(scope="module")
def big_map():
    side = 1500
    rng = np.random.default_rng(7)
    occupancy = (rng.random((side, side)) < 0.2).astype(np.uint8)
    path = walk(side, 2500, seed=8)
    occupancy[path[:, 1], path[:, 0]] = 0
    return occupancy, rng.random((side, side)) * (occupancy == 0), path


def assert_path_visible(image, path, cells_a_pixel, slack):
    """Every path cell has the path's (or a marker's) colour within ``slack`` pixels of where it is."""
    shown = (colour_mask(image, PATH_COLOUR) | colour_mask(image, START_COLOUR)
             | colour_mask(image, GOAL_COLOUR))
    near = dilate(shown, slack)
    px = ((path + 0.5) / cells_a_pixel - 0.5).round().astype(int)
    missing = ~near[px[:, 1], px[:, 0]]
    assert not missing.any(), path[missing][:5]


def test_a_big_map_keeps_its_path_markers_legend_and_scale(big_map):
    occupancy, prob, path = big_map
    start, goal = tuple(path[0]), tuple(path[-1])
    image = render_plan(occupancy, prob, path, start, goal)
    assert image.shape[1] == 1500 and 1500 < image.shape[0] < 1700  # one pixel a cell, the strip below
    picture, footer = image[:1500], image[1500:]
    assert_path_visible(picture, path, 1, slack=1)
    # the path is a line 5 pixels wide (1500 / 300), not one pixel a cell, and its markers are discs
    cells = len(np.unique(path, axis=0))
    assert colour_mask(picture, PATH_COLOUR).sum() > 2.5 * cells
    assert colour_mask(picture, START_COLOUR).sum() > 50 and colour_mask(picture, GOAL_COLOUR).sum() > 50
    # the legend: non-background pixels, the swatches of what is drawn, text
    assert (~colour_mask(footer, FOOTER_BACKGROUND)).sum() > 1000
    for colour in (PATH_COLOUR, START_COLOUR, GOAL_COLOUR, WHITE, FOOTER_TEXT):
        assert colour_mask(footer, colour).any(), colour
    assert not colour_mask(footer, WAYPOINT_COLOUR).any()  # no waypoints, no entry
    # the scale bar: a long run of FOOTER_TEXT in one row
    assert colour_mask(footer, FOOTER_TEXT).sum(axis=1).max() > 150


def test_an_overview_keeps_single_obstacles_and_the_path(big_map):
    occupancy, prob, path = big_map
    sparse = np.zeros_like(occupancy)
    sparse[700, 901] = 1  # one obstacle cell, alone in its 3x3 block
    sparse[path[:, 1], path[:, 0]] = 0
    image = render_plan(sparse, np.zeros(sparse.shape), path, tuple(path[0]), tuple(path[-1]),
                        max_side=500, legend=False)
    assert image.shape == (500, 500, 3)
    assert tuple(image[700 // 3, 901 // 3]) == WHITE
    assert colour_mask(image, WHITE).sum() == 1
    assert_path_visible(image, path, 3, slack=1)
    dense = render_plan(occupancy, prob, path, tuple(path[0]), tuple(path[-1]), max_side=500)
    assert dense.shape[1] == 500 and dense.shape[0] < 600
    assert_path_visible(dense[:500], path, 3, slack=1)


def test_scale_bar_lengths_and_words():
    assert nice_scale(1.0, 200, whole=True) == (200.0, 200.0)
    assert nice_scale(1 / 64, 150, whole=True) == (2.0, 128.0)
    assert nice_scale(3.0, 170, whole=True) == (500.0, 500 / 3)
    assert nice_scale(0.05, 170, whole=False) == (5.0, 100.0)
    assert nice_scale(1.0, 0.5, whole=True) == (1.0, 1.0)  # never less than a cell
    assert scale_label(20.0, None) == "20 cells" and scale_label(1.0, None) == "1 cell"
    assert scale_label(0.5, 0.05) == "0.5 m (10 cells)"
    in_cells = render_plan(OCC, P, PATH, START, GOAL, scale=16)
    in_metres = render_plan(OCC, P, PATH, START, GOAL, scale=16, resolution=0.05)
    assert in_cells.shape == in_metres.shape and (in_cells != in_metres).any()  # other words


# --- files ---------------------------------------------------------------------------------

@pytest.mark.parametrize("name, image_format", [("x.png", "PNG"), ("x.PNG", "PNG"), ("x.jpg", "JPEG"),
                                                ("x.jpeg", "JPEG"), ("x.JPG", "JPEG")])
def test_the_format_follows_the_suffix(tmp_path, name, image_format):
    image = render_plan(OCC, P, PATH, START, GOAL, scale=16)
    save_render(image, tmp_path / name)
    with Image.open(tmp_path / name) as written:
        assert written.format == image_format and written.size == (image.shape[1], image.shape[0])
        pixels = np.asarray(written.convert("RGB"))
    if image_format == "PNG":
        np.testing.assert_array_equal(pixels, image)
    else:  # lossy, but close, colours too (no chroma subsampling)
        assert np.abs(pixels.astype(int) - image).mean() < 3
    assert not list(tmp_path.glob(".*tmp"))


@pytest.mark.parametrize("name", ["x.gif", "x.bmp", "x", "x.png.txt", "x.tif"])
def test_other_names_are_refused(tmp_path, name):
    with pytest.raises(InputError) as error:
        save_render(np.zeros((2, 2, 3), np.uint8), tmp_path / name)
    message = str(error.value)
    assert "\n" not in message and message.startswith(f"--render {tmp_path / name}")
    assert message.endswith("expected a file name ending in .png, .jpg or .jpeg")
    assert not list(tmp_path.iterdir())
    assert render_format("a/b.jpeg") == "JPEG"


# --- the command line ----------------------------------------------------------------------

@pytest.fixture
def wall_png(tmp_path):
    """A 40x30 map with a wall to go round."""
    occupancy = np.zeros((30, 40), dtype=np.uint8)
    occupancy[0:24, 18:21] = 1
    path = tmp_path / "wall.png"
    Image.fromarray(np.where(occupancy == 1, 0, 255).astype(np.uint8)).save(path)
    return path


def test_plan_render_jpeg_with_smooth(tmp_path, wall_png):
    out = tmp_path / "new" / "folder" / "x.jpg"
    result = run(wall_png, "--start", "2,2", "--goal", "37,2", "--smooth", "--render", out)
    assert result.exit_code == 0, result.output
    answer = json.loads(result.stdout)
    assert answer["waypoints"] and len(answer["waypoints"]) >= 3
    with Image.open(out) as written:  # the folders were made
        assert written.format == "JPEG"
        pixels = np.asarray(written.convert("RGB")).astype(int)
    assert pixels.shape[1] == 40 * 12 and pixels.shape[0] > 30 * 12  # 512 // 40 pixels a cell, the legend below
    near = lambda colour: (np.abs(pixels - colour).max(axis=2) < 40)  # noqa: E731 (JPEG: close, not exact)
    for x, y in answer["waypoints"][1:-1]:  # a green dot at each corner of the smoothed path
        cx, cy = round((x + 0.5) * 12 - 0.5), round((y + 0.5) * 12 - 0.5)
        assert near(WAYPOINT_COLOUR)[cy - 1:cy + 2, cx - 1:cx + 2].any(), (x, y)
    assert near(START_COLOUR)[2 * 12 + 6, 2 * 12 + 6] and near(GOAL_COLOUR)[2 * 12 + 6, 37 * 12 + 6]
    assert not list(out.parent.glob(".*tmp"))


def test_plan_render_refuses_another_suffix_before_any_work(tmp_path):
    out = tmp_path / "x.gif"
    result = run(tmp_path / "no-such-map.png", "--start", "0,0", "--goal", "1,1", "--render", out)
    assert_bad_input(result, f"--render {out}", "expected a file name ending in .png, .jpg or .jpeg")
    assert not out.exists()


def test_plan_help_says_what_render_writes():
    from support import runner

    from vikpath.cli.app import app

    text = " ".join(runner.invoke(app, ["plan", "--help"]).output.replace("│", " ").split())
    assert "JPEG for .jpg/.jpeg" in text and "missing folders are made" in text


def test_the_legend_names_the_partly_observed_colours_only_where_drawn():
    from vikpath.io.render import legend_entries

    visible = np.ones_like(OCC)
    visible[:, 3] = 0
    inferred = np.zeros(OCC.shape, dtype=bool)
    kinds = lambda **given: [kind for kind, _ in legend_entries(path=True, waypoints=False, **given)]  # noqa: E731
    assert kinds(visible=None, inferred=None, occupancy=OCC) == ["obstacle", "free", "path", "start", "goal"]
    assert "unknown" in kinds(visible=visible, inferred=inferred, occupancy=OCC)
    occupancy = OCC.copy()
    occupancy[1, 3] = 1
    assert "hidden" in kinds(visible=visible, inferred=inferred, occupancy=occupancy)
    inferred[1, 3] = True  # a planner's occupancy holds the obstacles P inferred: orange, not hidden
    assert {"inferred"} <= set(kinds(visible=visible, inferred=inferred, occupancy=occupancy))
    assert "hidden" not in kinds(visible=visible, inferred=inferred, occupancy=occupancy)
    image = render_plan(occupancy, P, PATH, START, GOAL, scale=16, visible=visible, inferred=inferred)
    footer = image[3 * 16:]
    assert colour_mask(footer, INFERRED_OBSTACLE_COLOUR).any() and not colour_mask(footer, HIDDEN_OBSTACLE_COLOUR).any()
