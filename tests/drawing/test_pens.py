"""Which rack pen draws which layer: by colour, as listed, or by a mapping."""

from __future__ import annotations

import pytest

from drawbot.config.scene import PEN_COLOURS
from drawbot.drawing.pens import assign_pens, nearest_pen, parse_colour

RACK = {name: rgba[:3] for name, rgba in PEN_COLOURS.items()}


@pytest.mark.parametrize(("colour", "pen"), [
    ("#ff0000", "red"), ("#d62728", "red"), ("#ff7f0e", "red"),  # orange: the nearest hue is red's
    ("#1f77b4", "blue"),  # nearer black in plain L*a*b* distance, but a blue
    ("#000080", "blue"), ("#2ca02c", "green"), ("#00ff00", "green"),
    ("#000000", "black"), ("#333333", "black"), ("#808080", "black"), ("red", "red"), ("#00f", "blue"),
])
def test_nearest_pen_by_hue_for_colours_and_by_lightness_for_greys(colour: str, pen: str) -> None:
    assert nearest_pen(colour, RACK) == pen


def test_a_rack_without_coloured_pens_takes_the_nearest_in_lab() -> None:
    greys = {"black": (0.05, 0.05, 0.05), "grey": (0.5, 0.5, 0.5)}
    assert nearest_pen("#ff0000", greys) == "grey"
    assert nearest_pen("#101010", greys) == "black"


def test_parse_colour() -> None:
    assert parse_colour("#FFffff") == (1.0, 1.0, 1.0)
    assert parse_colour("black") == (0.0, 0.0, 0.0)
    assert parse_colour("notacolour") is None and parse_colour("#12345") is None


LAYERS = [("outline", "#ff8fb1"), ("eyes", "#000000"), ("cheek", "#e0204a")]


def test_no_pens_given_chooses_by_colour() -> None:
    choices, warnings = assign_pens(LAYERS, RACK, None)
    assert [(c.layer, c.pen, c.how) for c in choices] == [
        ("outline", "red", "nearest colour"), ("eyes", "black", "nearest colour"), ("cheek", "red", "nearest colour")]
    assert warnings == []


def test_a_list_gives_layer_i_the_ith_pen_and_never_wraps() -> None:
    choices, warnings = assign_pens(LAYERS, RACK, ("red", "black", "blue"))
    assert [c.pen for c in choices] == ["red", "black", "blue"] and {c.how for c in choices} == {"listed"}
    with pytest.raises(ValueError, match=r"3 layers \(outline, eyes, cheek\) but 2 pen\(s\) are listed \(red, black\)"):
        assign_pens(LAYERS, RACK, ("red", "black"))
    _, warnings = assign_pens(LAYERS[:1], RACK, ("red", "black"))
    assert warnings == ["pens black are listed but the artwork has only 1 layer(s) (outline); they draw nothing"]


def test_a_mapping_by_layer_name_or_colour_and_the_rest_by_colour() -> None:
    choices, _ = assign_pens(LAYERS, RACK, {"outline": "blue", "#E0204A": "green"})
    assert [(c.pen, c.how) for c in choices] == [("blue", "named"), ("black", "nearest colour"), ("green", "by colour")]
    with pytest.raises(ValueError, match=r"'nose' names no layer or colour of the artwork; its layers: 'outline'"):
        assign_pens(LAYERS, RACK, {"nose": "red"})


def test_describe() -> None:
    (choice,), _ = assign_pens([("circle", "#000000")], RACK, ("black",))
    assert choice.describe() == "layer 'circle' (#000000) -> black (listed)"
