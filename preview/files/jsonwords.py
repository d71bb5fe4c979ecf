"""JSON checked against a schema, its errors in words a user can act on.

    a JSON value ──kind_of──▶ "the number 1e+300", "an array", …
    jsonschema.ValidationError ──describe──▶ "expected a number, found the string 'x'"
    a schema with $defs ──inline_refs──▶ the same schema without references (faster to check)

The skeleton file and ``golden.json`` are both checked this way, so their
errors read alike.
"""

from __future__ import annotations

import difflib
import json
import math
import reprlib
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import jsonschema


def inline_refs(node, defs: dict):
    """Replace ``{"$ref": "#/$defs/x"}`` by a copy of ``x``.

    The file keeps ``$defs`` for readability; resolving references costs
    jsonschema a third of its time per bone, which a 10 000-bone file feels.
    """
    if isinstance(node, list):
        return [inline_refs(x, defs) for x in node]
    if not isinstance(node, dict):
        return node
    node = {k: inline_refs(v, defs) for k, v in node.items() if k != "$defs"}
    ref = node.pop("$ref", None)
    return node if ref is None else {**inline_refs(defs[ref.removeprefix("#/$defs/")], defs), **node}


SHORT = reprlib.Repr()


SHORT.maxstring = SHORT.maxother = 40


def number_words(x) -> str:
    """A number as JSON spells it (NaN, Infinity), shortened."""
    return json.dumps(x) if isinstance(x, float) and not math.isfinite(x) else SHORT.repr(x)


def kind_of(value) -> str:
    """How a user would name a JSON value in an error message."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return f"the number {number_words(value)}"
    if isinstance(value, str):
        return f"the string {SHORT.repr(value)}"
    return "an array" if isinstance(value, list) else "an object"


TYPE_WORDS = {"object": "an object", "array": "an array", "string": "a string",
               "number": "a number", "integer": "an integer", "null": "null", "boolean": "true or false"}


PATTERN_WORDS = {"\\S": "must not be empty or blank", "^#[0-9A-Fa-f]{6}$": 'expected "#rrggbb" (six hex digits)'}


def describe(error: jsonschema.ValidationError) -> str:
    """One schema error as a sentence that says what was expected."""
    kw, value, schema = error.validator, error.instance, error.schema
    if kw == "type":
        types = error.validator_value if isinstance(error.validator_value, list) else [error.validator_value]
        return f"expected {' or '.join(TYPE_WORDS[t] for t in types)}, found {kind_of(value)}"
    if kw == "anyOf" and all(isinstance(branch.get("type"), str) for branch in error.validator_value):
        # best_match left the anyOf itself: the value fits none of the branches' types.
        types = [branch["type"] for branch in error.validator_value]
        return f"expected {' or '.join(TYPE_WORDS[t] for t in types)}, found {kind_of(value)}"
    if kw == "required":
        missing = [k for k in error.validator_value if k not in value]
        hint = " (null for the root)" if missing[0] == "parent" else ""
        return f"missing key {missing[0]!r}{hint}"
    if kw == "additionalProperties":
        allowed = list(schema.get("properties", {}))
        extra = next(k for k in value if k not in allowed)
        close = difflib.get_close_matches(extra, allowed, n=1)
        hint = f"did you mean {close[0]!r}?" if close else "expected one of " + ", ".join(allowed)
        return f"unknown key {SHORT.repr(extra)}; {hint}"
    if kw in ("minItems", "maxItems"):
        if schema.get("minItems") == schema.get("maxItems"):
            return f"expected exactly {schema['minItems']} numbers, found {len(value)}"
        return f"expected at least {schema['minItems']} item, found {len(value)}"
    if kw == "enum":
        options = error.validator_value
        expected = repr(options[0]) if len(options) == 1 else "one of " + ", ".join(map(repr, options))
        return f"expected {expected}, found {kind_of(value)}"
    if kw in ("pattern", "minLength"):
        return PATTERN_WORDS.get(schema.get("pattern"), f"does not match {schema.get('pattern')!r}")
    if kw in ("minimum", "maximum", "exclusiveMinimum", "exclusiveMaximum"):
        bounds = {"minimum": "at least", "maximum": "at most",
                  "exclusiveMinimum": "more than", "exclusiveMaximum": "less than"}
        return f"expected a number {bounds[kw]} {error.validator_value}, found {number_words(value)}"
    return error.message[:200]
