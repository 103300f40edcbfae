"""The corpora: the validator passes on the shipped corpus, the minimums hold, splits are clean."""
import json
import re
import subprocess
import sys

import pytest

from corpora.format import entry_from_json, from_bracket, load_corpus, to_bracket
from corpora.splits import load_splits
from corpora.validate import validate_entry

CLI = [sys.executable, "-m", "lang2ltl"]


@pytest.fixture(scope="module")
def corpus():
    return load_corpus()


@pytest.fixture(scope="module")
def stats():
    res = subprocess.run(CLI + ["corpus", "stats", "--json"], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    return json.loads(res.stdout)


def test_validate_passes_on_the_shipped_corpus():
    res = subprocess.run(CLI + ["corpus", "validate", "corpora/"], capture_output=True, text=True)
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-500:]
    assert "0 problem(s)" in res.stderr


def test_minimums(stats):
    assert stats["monologues"] >= 300 and stats["sentences"] >= 800
    assert stats["stacking_sentence_fraction"] >= 0.40
    assert stats["worlds"] >= 50 and stats["lemmas"] >= 150
    assert stats["hand_fraction"] >= 0.75
    assert all(n >= 15 for n in stats["phenomena"].values()), stats["phenomena"]
    assert stats["max_frame_share"] <= 0.02
    assert stats["test_frames_unseen"] >= 0.30
    contradictory = stats["outcomes"].get("unrealizable", 0) / stats["monologues"]
    assert 0.03 <= contradictory <= 0.10
    assert stats["outcomes"].get("missing_object", 0) >= 5
    assert set(stats["cube_counts"]) <= {str(n) for n in range(2, 9)}


def test_splits_are_by_world_and_the_lexical_holdout_never_leaks(corpus):
    sp = load_splits()
    by_id = {e.id: e for e in corpus}
    worlds = {name: {by_id[i].world_id for i in sp[name]} for name in ("train", "dev", "test")}
    assert not worlds["train"] & worlds["dev"] and not worlds["train"] & worlds["test"]
    assert not worlds["dev"] & worlds["test"]
    assert sum(len(sp[n]) for n in ("train", "dev", "test")) == len(corpus)
    words = set(sp["lexical_words"])
    assert words and sp["lexical"]
    for i in sp["lexical_train"]:
        assert not set(re.findall(r"[a-z]+", by_id[i].text.lower())) & words
    for i in sp["lexical"]:
        assert set(re.findall(r"[a-z]+", by_id[i].text.lower())) & words
        assert i not in sp["test"]


@pytest.mark.parametrize("folder", ["phrasings", "fresh"])
def test_the_held_back_sets_validate_and_no_model_trains_on_them(corpus, folder):
    """corpora/phrasings and corpora/fresh hold entries on training worlds that no split lists: the default
    training set (train and dev) never includes them, they use no held-out word, and they pass the full
    validator."""
    from corpora.format import CORPUS_DIR
    from lang2ltl.default_model import training_entries
    res = subprocess.run(CLI + ["corpus", "validate", f"corpora/{folder}"], capture_output=True, text=True)
    assert res.returncode == 0 and "0 problem(s)" in res.stderr, res.stdout[-2000:] + res.stderr[-500:]
    held = load_corpus([CORPUS_DIR / folder])
    assert len(held) >= 100
    ids = {e.id for e in held}
    assert not ids & {e.id for e in corpus} and not ids & {e.id for e in training_entries()}
    sp = load_splits()
    by_id = {e.id: e for e in corpus}
    train_worlds = {by_id[i].world_id for i in sp["train"]}
    assert {e.world_id for e in held} <= train_worlds
    words = set(sp["lexical_words"])
    assert not any(set(re.findall(r"[a-z]+", e.text.lower())) & words for e in held)


def test_bracket_notation_round_trips(corpus):
    for e in corpus[:40]:
        back = from_bracket(to_bracket(e))[0]
        assert back.text == e.text and back.sentences == e.sentences and back.expected == e.expected


BLOCK = """id: t-1
task: sorting
world: sort-01
source: hand
> [VP place(object=r1,region=in(left_bin)) Put [NP r1 the red cube] [PP in(left_bin) in [NP left_bin the left bin]].]
expect: final_state r1=left_bin
"""


def test_validator_checks_the_outcome_against_the_labels():
    (good,) = from_bracket(BLOCK)
    assert validate_entry(good) == []
    (wrong,) = from_bracket(BLOCK.replace("r1=left_bin", "r1=right_bin"))
    assert any("final state differs" in p for p in validate_entry(wrong))
    (bad_span,) = from_bracket(BLOCK)
    data = bad_span.to_json()
    data["sentences"][0]["phrases"][1]["span"] = [2, 20]
    assert any("overlap without nesting" in p for p in validate_entry(entry_from_json(data)))
    (bad_sym,) = from_bracket(BLOCK.replace("[NP r1 the", "[NP r7 the"))
    assert any("unknown object 'r7'" in p for p in validate_entry(bad_sym))
    (bad_rel,) = from_bracket(BLOCK.replace("[NP r1 the red cube]", "[NP r1 the red cube [PP right on the right]]"))
    assert any("is not right" in p for p in validate_entry(bad_rel))


def test_corpus_validate_reports_problems_with_exit_1(tmp_path):
    (good,) = from_bracket(BLOCK.replace("r1=left_bin", "r1=table"))
    path = tmp_path / "bad.jsonl"
    path.write_text(json.dumps(good.to_json()) + "\n")
    res = subprocess.run(CLI + ["corpus", "validate", str(path)], capture_output=True, text=True)
    assert res.returncode == 1 and "bad.jsonl:1: t-1: final state differs" in res.stdout


def test_eval_split_all_scores_every_entry_of_the_corpus_given(tmp_path):
    """`lang2ltl eval FILE --split all` scores entries that no split lists (the held-back phrasings)."""
    from corpora.format import CORPUS_DIR
    lines = (CORPUS_DIR / "phrasings" / "round10_a.jsonl").read_text().splitlines()[:2]
    f = tmp_path / "two.jsonl"
    f.write_text("\n".join(lines) + "\n")
    n = sum(len(json.loads(x)["sentences"]) for x in lines)
    res = subprocess.run(CLI + ["eval", str(f), "--split", "all", "--no-outcomes", "--json"],
                         capture_output=True, text=True)
    assert res.returncode == 0, res.stderr[-500:]
    out = json.loads(res.stdout)
    assert out["sentences"] == n
    assert out["final_state_accuracy"] is None    # skipped, not reported as 0
    none = subprocess.run(CLI + ["eval", str(f), "--no-outcomes"], capture_output=True, text=True)
    assert none.returncode == 2 and "no entries" in none.stderr   # the test split lists none of them
