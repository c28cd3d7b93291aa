"""spots.reason: the shipped example queries, through the embedded reasoner."""

from __future__ import annotations

from pathlib import Path

import pytest
import spots
from conftest import QUERIES


def test_query_file_ranks_the_right_receptacle_first() -> None:
    rankings = spots.reason(QUERIES / "bookshelf_genre.json")
    assert [r["ranked"][0]["name"] for r in rankings] == ["middle_tier", "bottom_tier", "top_tier"]
    for r in rankings:
        assert r["reasoner"] == "embedded"
        scores = [x["score"] for x in r["ranked"]]
        assert scores == sorted(scores, reverse=True)
        assert all(x["rationale"] for x in r["ranked"])


def test_dict_query() -> None:
    q = {
        "target": {"label": "apple", "attributes": {"colour": "red"}},
        "receptacles": [
            {
                "name": "a",
                "label": "shelf",
                "contents": [{"label": "banana", "attributes": {"color": "yellow"}}],
            },
            {
                "name": "b",
                "label": "shelf",
                "contents": [{"label": "can", "attributes": {"color": "red"}}],
            },
        ],
        "instruction": "sort by colour",
    }
    (r,) = spots.reason(q)
    assert r["ranked"][0]["name"] == "b"
    assert spots.reason([q, q]) == [r, r]  # deterministic


def test_bad_query_names_the_field() -> None:
    q = {"target": {"label": "book"}, "receptacles": [{"name": "a", "label": ""}]}
    with pytest.raises(spots.SceneError) as e:
        spots.reason(q)
    assert e.value.field == "receptacles[0].label"


def test_bad_reasoner_and_missing_file(tmp_path: Path) -> None:
    with pytest.raises(spots.SceneError) as e:
        spots.reason(QUERIES / "desk_or_bookshelf.json", reasoner="none")
    assert e.value.field == "reasoner"
    with pytest.raises(spots.SceneError) as e:
        spots.reason(tmp_path / "nope.json")
    assert e.value.file == str(tmp_path / "nope.json")


def test_verify_with_the_embedded_reasoner() -> None:
    # The dish rack is a receptacle, so the reasoner runs by default, as in the CLI.
    r = spots.verify(QUERIES.parent / "scenes" / "dish_rack_large.json", samples=3)
    assert r.reasoning is not None
    assert r.reasoning["chosen"] == "rack"
    assert r.reasoning["reasoner"] == "embedded"
    assert (r.candidates.reasonableness == 1.0).all()
    none = spots.verify(
        QUERIES.parent / "scenes" / "dish_rack_large.json", samples=3, reasoner="none"
    )
    assert none.reasoning is None and (none.candidates.reasonableness == 0.0).all()


def test_query_id_is_echoed_and_instruction_rules_apply_per_object() -> None:
    recs = [{"name": "basket", "label": "basket"}, {"name": "drawer", "label": "drawer"}]
    instruction = "Put clothes in the basket and toys in the drawer."
    rankings = spots.reason(
        [
            {
                "id": "q-shirt",
                "target": {"label": "shirt"},
                "receptacles": recs,
                "instruction": instruction,
            },
            {"target": {"label": "teddy bear"}, "receptacles": recs, "instruction": instruction},
        ]
    )
    assert rankings[0]["id"] == "q-shirt"
    assert "id" not in rankings[1]
    assert [r["ranked"][0]["name"] for r in rankings] == ["basket", "drawer"]
    assert "clothes in the basket" in rankings[0]["ranked"][0]["rationale"]
