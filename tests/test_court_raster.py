import pytest

from ballbot.court_raster import SurfaceColours, court_texture
from ballbot.geometry import itf_doubles_court

COLOURS = SurfaceColours(
    court_rgb=(0.0, 0.0, 1.0), runoff_rgb=(1.0, 0.0, 0.0), line_rgb=(1.0, 1.0, 1.0)
)


@pytest.fixture(scope="module")
def texture():
    court = itf_doubles_court()
    return court, court_texture(
        court, COLOURS, half_extent_m=court.area_half_extent_m, texel_m=0.01
    )


def texel(court, x_m, y_m):
    half_x, half_y = court.area_half_extent_m
    return int((half_y - y_m) / 0.01), int((x_m + half_x) / 0.01)  # row 0 at +y, column 0 at -x


def test_texture_covers_the_area_at_one_centimetre(texture):
    court, tex = texture
    assert tex.shape == (1829, 3657, 3)


def test_lines_court_and_runoff_are_where_the_geometry_puts_them(texture):
    court, tex = texture
    assert tuple(tex[texel(court, 0.0, -4.1)]) == (255, 255, 255)  # singles sideline centre
    assert tuple(tex[texel(court, -3.0, -2.0)]) == (0, 0, 255)  # service box: court colour
    assert tuple(tex[texel(court, -14.0, 0.0)]) == (255, 0, 0)  # behind the baseline: run-off
    assert tuple(tex[texel(court, -11.86, 2.0)]) == (255, 255, 255)  # inside the baseline


def test_a_line_edge_inside_a_texel_mixes_by_covered_area():
    court = itf_doubles_court()
    # Shift the raster by half a texel: the 5 cm lines then cover half of their edge texels.
    tex = court_texture(court, COLOURS, half_extent_m=(18.29, 9.15), texel_m=0.01)
    row = int((9.15 - 0.0) / 0.01)  # y just below 0 (centre service line spans +/- 2.5 cm)
    values = tex[row - 4 : row + 4, int((18.29 - 3.0) / 0.01), 1]  # green channel: line only
    assert sorted(set(values.tolist())) == [0, 128, 255]
    assert int(values.astype(int).sum()) == pytest.approx(
        5 * 255, abs=2
    )  # 5 cm of line, whatever the phase
