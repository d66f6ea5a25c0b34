"""The ground-station schema is written down once (gcs/leeway_gcs/schema.json): the tables of
docs/ground-station-schema.md are exactly the ones made from it, and its names fit MAVLink's fields. (The daemon's
side of the same file: tests/gcs_schema.rs.)"""
import os

from leeway_gcs import schema

DOC = os.path.join(os.path.dirname(__file__), "..", "..", "docs", "ground-station-schema.md")


def test_docs_tables_are_the_schema():
    text = open(DOC, encoding="utf-8").read()
    begin, end = "<!-- schema:begin -->\n", "<!-- schema:end -->"
    assert begin in text and end in text, "docs/ground-station-schema.md lost its schema markers"
    shown = text.split(begin, 1)[1].split(end, 1)[0]
    assert shown == schema.docs_tables(), (
        "docs/ground-station-schema.md's tables differ from schema.json; paste the output of\n"
        "  python -c 'from leeway_gcs import schema; print(schema.docs_tables(), end=\"\")'"
    )


def test_names_fit_mavlink_and_texts_classify():
    s = schema.SCHEMA
    assert all(len(v["name"]) <= 10 for v in s["named_value_float"])  # NAMED_VALUE_FLOAT.name
    assert all(len(p["name"]) <= 16 for p in s["params"])  # PARAM_VALUE.param_id
    assert all(len(t["text"]) <= 50 for t in s["statustext"])  # STATUSTEXT.text
    assert schema.DECISION_NAMES[0] == "lw_action"
    assert schema.classify_text("hold: ground station abort")["phase"] == "hold"
    assert schema.classify_text("goal reached")["phase"] == "goal"
    assert schema.classify_text("unknown parameter \"X\"")["text"] == "unknown parameter "
    assert schema.classify_text("LW_RULE 2 refused: range 0..1 integer")["phase"] is None
    assert schema.classify_text("pilot override: mode changed to 3")["phase"] == "override"
    assert schema.classify_text("refused: not armed+guided after 3 tries")["phase"] == "refused"
    assert schema.classify_text("hold: terrain 1.9 m above ground")["text"] == "hold: terrain "
    assert schema.classify_text("terrain guard: 2.1 m above ground, climbing")["phase"] is None
    assert schema.classify_text("something new") is None
    assert schema.param_meaning("LW_RULE", 1.0) == "expected"
