"""The suite's figure switch: ``SPACER_XCHECK_FIGURES=0`` makes save_figure write a stand-in."""

import io

import matplotlib.image

from comparison.output.plots.style import FIGURES_ENV, plt, save_figure, unrendered_png


def _figure():
    fig, ax = plt.subplots(figsize=(3, 2))
    ax.plot([0, 1], [0, 1])
    return fig


def test_figures_off_write_the_one_pixel_stand_in_and_close_the_figure(tmp_path, monkeypatch):
    monkeypatch.setenv(FIGURES_ENV, "0")
    fig = _figure()
    save_figure(fig, tmp_path / "f.png")
    assert (tmp_path / "f.png").read_bytes() == unrendered_png()
    assert not plt.fignum_exists(fig.number)
    assert matplotlib.image.imread(io.BytesIO(unrendered_png())).shape == (1, 1)  # a real PNG


def test_rendered_figures_are_rendered(tmp_path, rendered_figures):
    save_figure(_figure(), tmp_path / "f.png")
    image = matplotlib.image.imread(tmp_path / "f.png")
    assert image.shape[0] > 100 and image.shape[1] > 100
