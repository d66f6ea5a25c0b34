"""The daemon's ground-station schema (schema.json beside this file): names of its
NAMED_VALUE_FLOATs, the STATUSTEXTs that say its phase, its parameters and commands."""
import json
import os

PATH = os.path.join(os.path.dirname(os.path.abspath(__file__)), "schema.json")


def load(path=PATH):
    with open(path, encoding="utf-8") as f:
        return json.load(f)


SCHEMA = load()
COMPONENT = SCHEMA["component"]
DECISION_NAMES = [v["name"] for v in SCHEMA["named_value_float"] if v["group"] == "decision"]
COMMANDS = {c["verb"]: c for c in SCHEMA["commands"]}


def value_codes(name, schema=SCHEMA):
    """A coded NAMED_VALUE_FLOAT's codes: {code: word} (lw_pcls 1 → 'goal'), {} if none."""
    for v in schema["named_value_float"]:
        if v["name"] == name:
            return {int(k): w for k, w in v.get("values", {}).items()}
    return {}


def classify_text(text, schema=SCHEMA):
    """The schema entry a daemon STATUSTEXT matches (exact entries first, then the longest
    prefix), or None for a text the schema does not know."""
    best = None
    for e in schema["statustext"]:
        if e["match"] == "exact" and text == e["text"]:
            return e
        if e["match"] == "prefix" and text.startswith(e["text"]):
            if best is None or len(e["text"]) > len(best["text"]):
                best = e
    return best


def param_meaning(name, value, schema=SCHEMA):
    """A parameter's value in words when the schema names it (LW_RULE 1 → 'expected')."""
    for p in schema["params"]:
        if p["name"] == name:
            v = p["values"].get("%g" % value)
            return v
    return None


def docs_tables(schema=SCHEMA):
    """The ground-station schema tables, made from the schema (docs/ground-station-schema.md holds
    exactly this text between its `schema` markers; tests/gcs/test_schema.py checks)."""
    out = ["| NAMED_VALUE_FLOAT | unit | meaning |", "| --- | --- | --- |"]
    for v in schema["named_value_float"]:
        out.append("| `%s` | %s | %s |" % (v["name"], v["unit"] or "-", v["meaning"]))
    out += ["", "| STATUSTEXT (component %d) | match | phase | severity | meaning |" % schema["component"],
            "| --- | --- | --- | --- | --- |"]
    for t in schema["statustext"]:
        out.append("| `%s` | %s | %s | %s | %s |" % (
            t["text"].rstrip() + ("…" if t["match"] == "prefix" else ""), t["match"],
            t["phase"] or "-", t["severity"], t["meaning"]))
    out += ["", "| parameter | meaning | values |", "| --- | --- | --- |"]
    for p in schema["params"]:
        vals = ", ".join("%s = %s" % kv for kv in sorted(p["values"].items())) or "-"
        out.append("| `%s` | %s | %s |" % (p["name"], p["meaning"], vals))
    out += ["", "| command (to component %d) | MAVLink | param1 |" % schema["component"],
            "| --- | --- | --- |"]
    for c in schema["commands"]:
        out.append("| %s | `%s` (%d) | %g |" % (c["verb"], c["name"], c["command"], c["param1"]))
    return "\n".join(out) + "\n"
