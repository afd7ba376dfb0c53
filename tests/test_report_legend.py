"""The occupancy legend: one entry per code, in the codes' own colours, on plots and on OpenCV images."""

import numpy as np

from cosim.report.legend import codes_in, draw_occupancy_legend, legend_entries
from cosim.world.codes import CODE_COLOURS_RGB, CODE_LABELS, Code


def test_every_code_has_a_label_and_a_colour():
    assert set(CODE_LABELS) == set(CODE_COLOURS_RGB) == set(Code)
    assert [label for label, _ in legend_entries()] == [CODE_LABELS[c] for c in sorted(Code)]


def test_codes_in_lists_the_known_codes_of_a_window():
    assert codes_in(np.array([[0, 1, 1], [3, 200, 7]], dtype=np.uint8)) == [0, 1, 3, 7]


def test_drawn_panel_holds_a_swatch_of_each_colour_present():
    img = np.full((600, 800, 3), 128, np.uint8)
    x0, y0, x1, y1 = draw_occupancy_legend(img, codes_present=[1, 3, 4])
    assert 0 <= x0 < x1 <= 800 and 0 <= y0 < y1 <= 600 and x1 > 600  # top-right corner
    panel = img[y0:y1, x0:x1].reshape(-1, 3)
    for code in (3, 4):
        assert (panel == CODE_COLOURS_RGB[code]).all(axis=1).sum() > 50
    assert not (panel == CODE_COLOURS_RGB[Code.SPEED_LIMIT]).all(axis=1).any()
    assert (img[:y0 - 1] == 128).all()  # nothing drawn outside the panel


def test_matplotlib_legend_keeps_the_existing_one(tmp_path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from cosim.report.legend import add_occupancy_legend
    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1], label="driven")
    ax.legend(loc="upper left")
    add_occupancy_legend(ax, [0, 1])
    texts = {t.get_text() for leg in [ax.get_legend(), *[a for a in ax.artists]] for t in leg.get_texts()}
    assert {"driven", "off road", "road"} <= texts
    fig.savefig(tmp_path / "x.png")
    plt.close(fig)
