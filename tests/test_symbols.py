"""The symbol inventory: text form round trips, validation against worlds, and sized spaces."""
import pytest

from lang2ltl.symbols import KINDS, PHENOMENA, BadSymbol, Symbol, SymbolSpace, parse_symbol
from lang2ltl.world import parse_world

WORLD = parse_world({"objects": [
    {"id": "r1", "type": "cube", "color": "red", "position": [0.0, 0.2, 0.02]},
    {"id": "b2", "type": "cube", "color": "blue", "position": [0.0, -0.2, 0.02]},
    {"id": "left_bin", "type": "bin", "position": [-0.1, 0.45, 0.0]},
]})

ROUND_TRIP = [
    "r1", "colour(red)", "leftmost", "near(b2)", "in(left_bin)", "on(table)", "arm(left)",
    "all(colour=red, except=b2)", "all(type=cube, rel=in(left_bin))", "rest(colour=blue)",
    "pick(object=r1, arm=left)", "place(object=r1, region=on(b2))",
    "sequence(first=pick(object=r1), then=place(object=r1, region=in(left_bin)))",
    "never(place(object=all(type=cube), region=in(left_bin)))", "never(arm(right))",
    "whenever(place(object=all(colour=red), region=in(left_bin)))",
    "until(rule=never(pick(object=b2)), state=state(object=r1, region=in(left_bin)))",
    "cancel", "correct(object=r1, region=on(b2))", "missing(colour=purple, type=cube)", "then",
]


@pytest.mark.parametrize("text", ROUND_TRIP)
def test_text_form_round_trips(text):
    sym = parse_symbol(text, WORLD)
    assert str(sym) == text
    assert parse_symbol(str(sym), WORLD) == sym


def test_argument_order_and_arm_forms_are_canonical():
    a = parse_symbol("place(arm=left, region=in(left_bin), object=r1)")
    b = parse_symbol("place(r1, in(left_bin), arm(left))")
    assert a == b and str(a) == "place(object=r1, region=in(left_bin), arm=left)"


def test_structure_distinguishes_red_on_blue_from_blue_on_red():
    assert parse_symbol("place(r1, on(b2))") != parse_symbol("place(b2, on(r1))")


@pytest.mark.parametrize("text, fragment", [
    ("place(r1)", "needs 'region'"),
    ("colour(rde)", "not a valid colour"),
    ("fly(r1)", "unknown symbol kind"),
    ("place(object=in(left_bin), region=r1)", "takes object or set"),
    ("pick(r1,", "expected"),
    ("in(r1)", "needs a bin"),
    ("on(left_bin)", "needs a cube or the table"),
    ("place(r9, in(left_bin))", "unknown object 'r9'"),
])
def test_bad_symbols_are_named(text, fragment):
    with pytest.raises(Exception) as info:
        parse_symbol(text, WORLD)
    assert fragment in str(info.value)


def test_never_takes_partial_patterns_but_actions_need_their_arguments():
    assert parse_symbol("never(place(region=in(left_bin)))", WORLD).kind == "never"
    with pytest.raises(BadSymbol):
        parse_symbol("place(region=in(left_bin))", WORLD)


def test_space_enumerates_base_symbols_and_sizes_grow_with_the_world():
    small = SymbolSpace(WORLD)
    base = small.base()
    assert Symbol.obj("r1") in base["object"]
    assert parse_symbol("in(left_bin)") in base["region"]
    assert parse_symbol("missing(colour=purple, type=cube)") in base["object"]
    assert parse_symbol("missing(colour=red, type=cube)") not in base["object"]
    bigger = parse_world({"objects": WORLD.to_json()["objects"] + [
        {"id": f"g{i}", "type": "cube", "color": "green", "position": [0.05, 0.1 * i - 0.3, 0.02]}
        for i in range(6)]})
    s1, s2 = small.sizes(), SymbolSpace(bigger).sizes()
    assert s2["object"] > s1["object"] and s2["action"] > s1["action"] and s2["total"] > s1["total"]


def test_every_phenomenon_names_real_kinds():
    for kinds in PHENOMENA.values():
        assert all(k in KINDS for k in kinds)
