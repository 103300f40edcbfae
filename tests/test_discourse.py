"""The MDCG context function G: cancellation and correction are not unions."""
from lang2ltl.discourse import advance, run
from lang2ltl.symbols import parse_symbol


def _roots(*roots):
    return [frozenset(parse_symbol(s) for s in r) for r in roots]


def test_never_mind_cancels_the_most_recent_instruction_and_empties_context():
    ctxs = run(_roots(["place(r1, in(left_bin))"], ["pick(b1)"], ["cancel"]),
               ["put r1 in the left bin", "pick up b1", "never mind"])
    final = ctxs[-1]
    assert [str(i.symbol) for i in final.instructions] == ["place(object=r1, region=in(left_bin))"]
    assert final.mentions == () and final.cancelled == (1,)


def test_correction_replaces_only_the_corrected_part():
    ctxs = run(_roots(["place(object=r1, region=in(left_bin), arm=left)"], ["correct(region=in(right_bin))"]),
               ["put r1 in the left bin with your left hand", "I meant the right bin"])
    (ins,) = ctxs[-1].instructions
    assert str(ins.symbol) == "place(object=r1, region=in(right_bin), arm=left)"
    assert ins.sentences == (0, 1) and ins.label.startswith("[s0][s1]")


def test_correction_of_the_object_inside_a_sequence_hits_its_last_step():
    ctxs = run(_roots(["sequence(first=pick(r1), then=place(r1, in(left_bin)))"], ["correct(region=on(b1))"]),
               ["pick up r1 and then put it in the left bin", "no wait, on b1"])
    (ins,) = ctxs[-1].instructions
    assert str(ins.symbol) == "sequence(first=pick(object=r1), then=place(object=r1, region=on(b1)))"


def test_context_tracks_recent_entities_and_their_distance():
    ctxs = run(_roots(["pick(b1)"], ["place(b1, in(right_bin))"]), ["", ""])
    before_second = ctxs[1]
    assert (1, parse_symbol("b1")) in before_second.recent_entities()
    after = ctxs[2]
    assert {str(s) for _, s in after.recent_entities()} >= {"b1", "in(right_bin)", "right_bin"}


def test_markers_travel_with_instructions_and_empty_roots_change_nothing():
    ctx = advance(run(_roots(["pick(b1)"]), [""])[-1], 1, [], "thanks")
    assert len(ctx.instructions) == 1
    ctx = advance(ctx, 2, [parse_symbol("then"), parse_symbol("place(b1, in(left_bin))")], "then in the bin")
    assert ctx.instructions[-1].markers == frozenset({"then"})


def test_cancel_or_correct_with_nothing_before_is_recorded_not_applied():
    ctxs = run(_roots(["cancel"], ["correct(region=in(left_bin))"]), ["never mind", "I meant the left bin"])
    assert ctxs[-1].instructions == () and ctxs[-1].unresolved == (0, 1)
