"""Phrase trees from spaCy on sentences in the styles untrained users write."""
import pytest

from lang2ltl.errors import BadInput
from lang2ltl.parse import MAX_CHARS, Parser, TextTooLong


@pytest.fixture(scope="module")
def parser():
    return Parser()


STYLES = [
    "Pick up the blue cube with your right hand.",
    "pick up the red block and put it in the left basket",                 # lowercase, no punctuation, run-on
    "grab the red cube then put it on the blue one",                       # run-on without "and"
    "put teh bleu cube in teh rigth bin",                                  # typos
    "put the cube that is next to the green one on top of the red cube",   # relative clause
    "Could you please take the leftmost yellow block and drop it into the crate on your right?",
    "Whenever you see a red cube, put it in the left bin.",
    "Don't touch the blue cube until the red one is in the bin.",
    "No wait, put it on the blue cube instead.",
    "never mind",
    "ok so um the green ones go in the bin on the left i guess",
]


def _check_tree(sent):
    ids = [p.id for p in sent.phrases]
    assert len(ids) == len(set(ids))
    assert sent.root.parent is None and sent.root.id == f"s{sent.index}.p0"
    for p in sent.phrases:
        for c in sent.children(p):
            assert c.parent == p.id
            assert p.span[0] <= c.span[0] and c.span[1] <= p.span[1]
        assert set(p.words) <= set(p.tokens)
    # every non-punctuation token belongs to exactly one phrase's words
    owned = [w for p in sent.phrases for w in p.words if not sent.tokens[w].pos == "PUNCT"]
    assert sorted(owned) == sorted(set(owned))
    assert sorted(set(owned)) == [t.i for t in sent.tokens if t.pos != "PUNCT" and t.text.strip()]


@pytest.mark.parametrize("text", STYLES)
def test_phrase_trees_are_well_formed(parser, text):
    parse = parser.parse(text)
    assert parse.sentences
    for sent in parse.sentences:
        _check_tree(sent)
        assert sent.parse_ms > 0


def test_imperative_gets_verb_root_with_argument_phrases(parser):
    sent = parser.parse("Drop it in the right bin.").sentences[0]
    assert sent.bracketed() == "[VP Drop [NP it] [PP in [NP the right bin]] .]"
    root = sent.root
    assert [c.type for c in sent.children(root)] == ["NP", "PP"]
    pp = sent.children(root)[1]
    assert "the right bin" == sent.text[sent.children(pp)[0].span[0]:sent.children(pp)[0].span[1]]


def test_run_on_keeps_both_verbs(parser):
    text = "grab the red cube then put it on the blue one"
    sent = parser.parse(text, [(0, len(text))]).sentences[0]  # as one sentence, whatever the segmenter says
    vps = [p for p in sent.phrases if p.type == "VP"]
    assert len(vps) == 2
    assert any(sent.tokens[p.head].lemma == "put" for p in vps)


def test_negation_and_subordinate_clauses_are_phrases(parser):
    sent = parser.parse("Don't touch the blue cube until the red one is in the bin.").sentences[0]
    types = {p.type for p in sent.phrases}
    assert {"NEG", "SBAR", "NP", "PP"} <= types
    sbar = next(p for p in sent.phrases if p.type == "SBAR")
    assert sent.text[sbar.span[0] - sent.span[0]:sbar.span[1] - sent.span[0]].startswith("until")


def test_spans_index_the_monologue_text(parser):
    text = "Pick up the blue cube. Drop it in the right bin. Then put the red ones in the left bin."
    parse = parser.parse(text)
    assert len(parse.sentences) == 3
    for sent in parse.sentences:
        assert text[sent.span[0]:sent.span[1]] == sent.text
        for p in sent.phrases:
            assert text[p.span[0]:p.span[1]].strip() == text[p.span[0]:p.span[1]]
    last = parse.sentences[2]
    np = [p for p in last.phrases if p.type == "NP"][0]
    assert text[np.span[0]:np.span[1]] == "the red ones"


def test_caller_segmentation_is_used(parser):
    text = "pick up the red cube and put it in the bin then the blue one in the other bin"
    parse = parser.parse(text, sentences=[(0, 42), (43, len(text))])
    assert [s.text for s in parse.sentences] == [text[:42], text[43:]]


def test_ids_are_stable_across_parses(parser):
    a = parser.parse("put the red cube on the blue cube").sentences[0]
    b = parser.parse("put the red cube on the blue cube").sentences[0]
    assert a.phrases == b.phrases


def test_bad_text(parser):
    with pytest.raises(BadInput, match="empty"):
        parser.parse("   ")
    with pytest.raises(TextTooLong):
        parser.parse("put the red cube in the bin. " * (MAX_CHARS // 20))
    with pytest.raises(BadInput):
        parser.parse("put it there", sentences=[(5, 3)])


def test_hundred_sentences_are_accepted(parser):
    text = " ".join(f"Put the red cube in the left bin number {i}." for i in range(100))
    assert len(parser.parse(text).sentences) == 100


def test_a_preposition_whose_object_spacy_made_a_modifier_heads_a_pp(parser):
    """"put purple on orange, please": spaCy attaches "orange" to "on" as an adjective and gives it no
    object; the preposition still heads a PP over a noun phrase, as "on the orange one" would. A particle
    and a preposition with a real object are unchanged."""
    sent = parser.parse("put Purple on orange, please.").sentences[0]
    pp = next(p for p in sent.phrases if p.type == "PP")
    kids = sent.children(pp)
    assert [k.type for k in kids] == ["NP"] and sent.tokens[kids[0].head].text == "orange"
    _check_tree(sent)
    assert parser.parse("pick it up").sentences[0].bracketed() == "[VP pick [NP it] [PRT up]]"
    assert parser.parse("Drop it in the right bin.").sentences[0].bracketed() == \
        "[VP Drop [NP it] [PP in [NP the right bin]] .]"



@pytest.mark.parametrize("text, side, noun", [
    ("red ones left bin", "left", "bin"),                       # "left" the verb, "bin" its object
    ("green, left bin.", "left", "bin"),                        # "left" an adjective heading "bin"
    ("grab the yelow with ur left hnad", "left", "hnad"),
])
def test_a_side_word_heading_the_bare_noun_after_it_is_that_nouns_modifier(parser, text, side, noun):
    """spaCy's small model reads "left" before a bare noun as the past of "leave" (or as the noun's head):
    the noun heads the phrase, "left" is one of its words, tagged and lemmatized as the adjective."""
    sent = parser.parse(text).sentences[0]
    _check_tree(sent)
    at = next(t.i for t in sent.tokens if t.text == noun)
    phrase = next(p for p in sent.phrases if p.head == at)
    words = [sent.tokens[i] for i in phrase.words]
    assert phrase.type == "NP" and side in [t.text for t in words]
    tok = next(t for t in words if t.text == side)
    assert (tok.pos, tok.lemma, tok.dep) == ("ADJ", side, "amod")


def test_a_side_verb_with_a_determiner_before_its_object_is_left_alone(parser):
    """"I left the cube on the table": a determiner comes between "left" and its object, a real verb."""
    sent = parser.parse("I left the cube on the table.").sentences[0]
    left = next(t for t in sent.tokens if t.text == "left")
    assert left.pos == "VERB" and left.lemma == "leave"
    assert sent.phrases[0].head == left.i


@pytest.mark.parametrize("text, noun", [
    ("red on yellow please", "yellow"),                       # "please" the preposition's object
    ("Red blocks into the left bin please.", "bin"),
    ("red to right bin pls", "bin"),
])
def test_a_courtesy_word_heading_the_noun_phrase_before_it_becomes_the_sentences_interjection(parser, text, noun):
    """spaCy's small model makes a final "please" the head of the noun phrase before it, so the preposition's
    object is "please"; the noun takes its place, and "please" is an interjection of the whole sentence."""
    sent = parser.parse(text).sentences[0]
    _check_tree(sent)
    at = next(t.i for t in sent.tokens if t.text == noun)
    pp = next(p for p in sent.phrases if p.type == "PP")
    kids = sent.children(pp)
    assert [sent.tokens[k.head].text for k in kids] == [noun]
    intj = next(p for p in sent.phrases if p.type == "INTJ")
    assert intj.parent == sent.root.id and at not in intj.tokens
    assert parser.parse("Pick up the red block, please.").sentences[0].bracketed() == \
        "[VP Pick [PRT up] [NP the red block] , [INTJ please] .]"


@pytest.mark.parametrize("text, verb", [
    ("Hmm, and don't touch any of the red ones.", "touch"),     # spaCy: "Hmm" the root, the command its conj
    ("Oh, and put the yellow one in the red bin first.", "put"),
    ("ok. hold the green one until the blue one is in the right bin.", "hold"),   # two fragments
    ("okay. the red one goes in the bin", "goes"),
])
def test_an_interjection_before_a_command_becomes_the_commands_interjection(parser, text, verb):
    """spaCy's small model heads "Oh, and put ..." by "Oh": the root would own the interjection's words and
    the command would be a phrase under it. The command's verb takes the root; "Oh" is its interjection."""
    sent = parser.parse(text, [(0, len(text))]).sentences[0]
    _check_tree(sent)
    assert sent.tokens[sent.root.head].text == verb and sent.root.type == "VP"
    assert [p.type for p in sent.children(sent.root)][0] == "INTJ"


def test_an_interjection_over_a_clause_with_its_own_subject_stays(parser):
    """"no no sorry the left one i mean" is a correction said around "I mean", not a command "mean"."""
    text = "no no sorry the left one i mean"
    sent = parser.parse(text, [(0, len(text))]).sentences[0]
    assert sent.root.type == "INTJ"


@pytest.mark.parametrize("text, obj", [
    ("hey robot, pick up the blue cube closest to the left bin", "the blue cube closest to the left bin"),
    ("Put the yellow cube closest to the green one into the right bin.", "the yellow cube closest to the green one"),
    ("put the red one closer to u on top of the other red", "the red one closer to u"),
])
def test_a_degree_modifier_after_the_object_modifies_the_object(parser, text, obj):
    """spaCy's small model makes "closest" in "pick up the blue cube closest to the left bin" an adverb of the
    verb, which reads the bin as where the cube goes; it is the object's modifier."""
    sent = parser.parse(text, [(0, len(text))]).sentences[0]
    _check_tree(sent)
    np_ = next(p for p in sent.children(sent.root) if p.type == "NP" and sent.phrase_text(p, text) == obj)
    assert [c.type for c in sent.children(np_)] == ["ADJP"]


@pytest.mark.parametrize("text, colour", [
    ("green off the blue first", "green"),
    ("then blue on it", "blue"),
    ("Left hand: blue into the bin.", "blue"),
])
def test_a_colour_word_read_as_a_verb_names_a_cube(parser, text, colour):
    """spaCy's small model reads the colour that opens a terse command as its verb; it is a noun, and the
    sentence a fragment about that cube (grounded as the placement it describes)."""
    sent = parser.parse(text, [(0, len(text))]).sentences[0]
    _check_tree(sent)
    tok = next(t for t in sent.tokens if t.lower == colour)
    assert tok.pos == "NOUN" and not any(t.pos == "VERB" for t in sent.tokens)


@pytest.mark.parametrize("text", ["Sort all of them by colour please.", "Right, sort this lot out, chop chop."])
def test_sort_not_followed_by_of_is_the_verb(parser, text):
    """spaCy's small model reads "sort" as the adverb of "sort of" and the command as its object's phrase."""
    sent = parser.parse(text, [(0, len(text))]).sentences[0]
    _check_tree(sent)
    sort = next(t for t in sent.tokens if t.lower == "sort")
    assert sort.pos == "VERB"
    assert any(p.type == "VP" and p.head == sort.i for p in sent.phrases)
    other = parser.parse("it is sort of red", [(0, 17)]).sentences[0]
    assert next(t for t in other.tokens if t.lower == "sort").pos == "ADV"


@pytest.mark.parametrize("text, second", [
    ("Now move the red cube to the right bin and the blue cube to the left bin.", "the blue cube to the left bin"),
    ("the blue goes on the green and the green on the blue", "the green on the blue"),
])
def test_a_gapped_conjunct_inside_a_destination_is_the_verbs(parser, text, second):
    """spaCy's small model hangs "and the blue cube to the left bin" inside "the right bin", as if the bin were
    also a blue cube; with its own destination it is the verb's second instruction (the verb left out)."""
    sent = parser.parse(text, [(0, len(text))]).sentences[0]
    _check_tree(sent)
    conj = next(p for p in sent.phrases if sent.phrase_text(p, text) == second)
    assert sent.tokens[sent.root.head].pos in ("VERB", "AUX") and conj.parent == sent.root.id
    dest = next(p for p in sent.children(sent.root) if p.type == "PP")
    assert "and" not in sent.phrase_text(dest, text)
    # a conjunct with no destination of its own stays where spaCy put it
    plain = "Put the red one in the left bin and the right bin."
    s2 = parser.parse(plain, [(0, len(plain))]).sentences[0]
    dest2 = next(p for p in s2.children(s2.root) if p.type == "PP")
    assert s2.phrase_text(dest2, plain).endswith("and the right bin")


@pytest.mark.parametrize("text, dest, holder", [
    ("First of all, put the black one on your right into the right bin.", "into the right bin", "root"),
    ("Everything on the left into the left crate, everything on the right into the right crate.",
     "into the right crate", "everything on the right into the right crate"),
])
def test_a_destination_hung_on_a_side_word_belongs_to_what_the_side_describes(parser, text, dest, holder):
    """spaCy's small model hangs "into the right bin" on "your right", as if the side of the table held a
    bin; the destination is where the cube goes: the verb's, or the gapped conjunct's."""
    sent = parser.parse(text, [(0, len(text))]).sentences[0]
    _check_tree(sent)
    pp = next(p for p in sent.phrases if sent.phrase_text(p, text) == dest)
    parent = sent.root if holder == "root" else next(p for p in sent.phrases if sent.phrase_text(p, text) == holder)
    assert pp.parent == parent.id
    # a relation on a side word is left alone ("the one at the back of the table")
    other = "Put the one at the back of the table in the bin."
    s2 = parser.parse(other, [(0, len(other))]).sentences[0]
    assert any(s2.phrase_text(p, other) == "at the back of the table" for p in s2.phrases)
