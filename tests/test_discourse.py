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


def test_entities_named_in_any_phrase_stay_for_two_sentences_and_cancel_clears_them():
    """"The yellow cube [in the left bin] stays there. Put the other one in [the same bin]": the bin is
    named only inside a description, so the root's entities miss it; ``named`` keeps it."""
    from lang2ltl.discourse import Context
    y1, left_bin, b1 = parse_symbol("y1"), parse_symbol("left_bin"), parse_symbol("b1")
    ctx = advance(Context(), 0, [parse_symbol("never(pick(y1))")], "y1 stays", named=[y1, left_bin])
    assert (1, left_bin) in ctx.recent_named() and (1, left_bin) not in ctx.recent_entities()
    ctx = advance(ctx, 1, [], "that's the yellow one", named=[b1])   # no instruction: still recorded
    assert {(d, str(s)) for d, s in ctx.recent_named()} >= {(2, "left_bin"), (1, "b1")}
    ctx = advance(ctx, 2, [parse_symbol("pick(b1)")], "pick it up")
    assert left_bin not in {s for _, s in ctx.recent_named()}       # three sentences back: gone
    assert advance(ctx, 3, [parse_symbol("cancel")], "never mind").named == ()


def test_an_object_correction_moves_the_pick_of_the_same_sentence_too():
    """"Take the red one at the back and put it in the left bin. Oops, the front one": both the pick
    and the place concern the front cube now; a region correction changes only the placement."""
    ctxs = run(_roots(["pick(r3)", "place(r3, in(left_bin))"], ["correct(object=r1)"]),
               ["take r3 and put it in the left bin", "oops, the front one"])
    assert sorted(str(i.symbol) for i in ctxs[-1].instructions) == [
        "pick(object=r1)", "place(object=r1, region=in(left_bin))"]
    assert all(i.sentences == (0, 1) for i in ctxs[-1].instructions)
    ctxs = run(_roots(["pick(r3)", "place(r3, in(left_bin))"], ["correct(region=in(right_bin))"]), ["", ""])
    assert sorted(str(i.symbol) for i in ctxs[-1].instructions) == [
        "pick(object=r3)", "place(object=r3, region=in(right_bin))"]


def _final(roots):
    return [str(i.symbol) for i in run(_roots(*roots))[-1].instructions]


def test_a_correction_reaches_the_instruction_of_its_sentence_it_is_about():
    # "Stack black on white and drop red in the bin. No, the other way round: white on black."
    assert _final([["place(k1, on(w1))", "place(r1, in(bin))"], ["correct(object=w1, region=on(k1))"]]) == \
        ["place(object=w1, region=on(k1))", "place(object=r1, region=in(bin))"]
    # "Red in the left bin, blue in the right one. No, the blue goes in the left one too."
    assert _final([["place(r1, in(left_bin))", "place(b1, in(right_bin))"], ["correct(object=b1, region=in(left_bin))"]]) \
        == ["place(object=b1, region=in(left_bin))", "place(object=r1, region=in(left_bin))"]


def test_a_correction_skips_an_instruction_it_would_not_change():
    # "Never put red in the left bin, and put blue in the right bin. No wait, the left bin."
    assert _final([["never(place(r1, in(left_bin)))", "place(b1, in(right_bin))"], ["correct(region=in(left_bin))"]]) == \
        ["place(object=b1, region=in(left_bin))", "never(place(object=r1, region=in(left_bin)))"]


def test_what_a_cancelling_sentence_says_next_still_applies():
    # "Put the blue block on the table. Never mind, leave it alone. Pick up the green one."
    ctxs = run(_roots(["place(b1, on(table))"], ["cancel", "never(pick(b1))"], ["pick(g1)"]))
    final = ctxs[-1]
    assert [str(i.symbol) for i in final.instructions] == ["never(pick(object=b1))", "pick(object=g1)"]
    assert final.cancelled == (0,) and [i.sentence for i in final.instructions] == [1, 2]


def test_a_correction_that_fits_no_recent_instruction_reaches_an_earlier_one_or_none():
    # "Put the red one in the left bin. Leave the others alone. Sorry, I meant the right bin."
    assert _final([["place(r1, in(left_bin))"], ["never(pick(rest(type=cube)))"], ["correct(region=in(right_bin))"]]) \
        == ["place(object=r1, region=in(right_bin))", "never(pick(object=rest(type=cube)))"]
    # "Leave the blue one alone. I meant on the green one": nothing to correct, recorded as unresolved.
    ctxs = run(_roots(["never(pick(b1))"], ["correct(region=on(g1))"]))
    assert [str(i.symbol) for i in ctxs[-1].instructions] == ["never(pick(object=b1))"]
    assert ctxs[-1].unresolved == (1,)
    # "Pick up the red cube. I meant put it in the bin": a pick gains the destination.
    assert _final([["pick(r1)"], ["correct(region=in(bin))"]]) == ["place(object=r1, region=in(bin))"]


def test_taking_a_cube_off_comes_before_putting_it_elsewhere_in_one_sentence():
    # "Take it off and put it on the other red one."
    assert _final([["place(r2, on(r1))", "place(r2, on(table))"]]) == \
        ["place(object=r2, region=on(table))", "place(object=r2, region=on(r1))"]
