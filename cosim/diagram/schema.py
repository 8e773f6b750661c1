"""The shape of a diagram file, checked with JSON Schema.

The schema says which keys exist and what type each value has; problems found
are mapped back to the file and line of the offending value, with a
did-you-mean for misspelt keys. Meaning (ports that exist, sizes that match)
is checked later, when the plan is built.

An application adds top-level sections of its own (what the paper an experiment
reproduces reports, say) with :func:`register_section` from its plugin
(:mod:`cosim.plugins`); a diagram's schema is :data:`DIAGRAM` with them
(:func:`diagram_schema`).
"""

from __future__ import annotations

import copy

import jsonschema

from cosim.choices import ALGORITHMS, COUPLING_METHODS, ENGINES
from cosim.diagram.located import LocatedDoc
from cosim.errors import Problem, choices, did_you_mean, shown, shown_name
from cosim.plugins import Registry

_number = {"type": "number"}
_positive = {"type": "number", "exclusiveMinimum": 0}
_port_ref = {"type": "string", "pattern": r"^[^.\s]+\..+$"}
_var_list = {"oneOf": [{"type": "string"}, {"type": "array", "items": {"type": "string"},
                                               "minItems": 1}]}

POWER_PORT = {
    "type": "object",
    "additionalProperties": False,
    "required": ["kind", "effort", "flow"],
    "properties": {
        "kind": {"type": "string"},
        "effort": _var_list,
        "flow": _var_list,
        "energy": {"type": "string"},
    },
}

BLOCK = {
    "type": "object",
    "additionalProperties": False,
    "properties": {
        "type": {"type": "string"},
        "fmu": {"type": "string"},
        "use": {"type": "string"},
        "description": {"type": "string"},
        "parameters": {"type": "object"},
        "step": _positive,
        "fmi_type": {"enum": ["CoSimulation", "ModelExchange"]},
        "substeps": {"type": "integer", "minimum": 1},
        "solver": {"enum": ["rk4", "rk45"]},
        "tolerance": {"type": "object", "additionalProperties": False,
                      "properties": {"relative": _positive, "absolute": _positive}},
        "ports": {"type": "object", "additionalProperties": POWER_PORT},
        "vectors": {"type": "object", "additionalProperties": {
            "type": "array", "items": {"type": "string"}, "minItems": 1}},
        "energy": {
            "type": "object",
            "additionalProperties": False,
            "properties": {"stored": {"type": "string"}, "dissipated": {"type": "string"},
                           "supplied": {"type": "string"},
                           "passive_one_port": {"type": "boolean"}},
        },
    },
}

CONNECTION = {
    "type": "object",
    "additionalProperties": False,
    "required": ["from", "to"],
    "properties": {
        "from": _port_ref,
        "to": _port_ref,
        "gain": _number,
        "check_units": {"type": "boolean"},
    },
}

#: How a bond's two sides exchange effort and flow (see cosim.engine.coupling).
COUPLING = {
    "type": "object",
    "additionalProperties": False,
    "required": ["method"],
    "properties": {
        "method": {"enum": list(COUPLING_METHODS)},
        "gain": {"type": "number", "exclusiveMinimum": 0, "maximum": 2},
        "max_damping": _positive,
    },
}

#: The top-level ``coupling:``: a default for every bond, and per bond by name (for bonds
#: an included file declares).
COUPLING_SECTION = {
    "type": "object",
    "additionalProperties": False,
    "properties": {**COUPLING["properties"],
                   "bonds": {"type": "object", "additionalProperties": COUPLING}},
}

BOND = {
    "type": "object",
    "additionalProperties": False,
    "required": ["between"],
    "properties": {
        "between": {"type": "array", "items": _port_ref, "minItems": 2, "maxItems": 2},
        "name": {"type": "string", "pattern": r"^[A-Za-z_][A-Za-z0-9_\-]*$"},
        "coupling": COUPLING,
    },
}

EVENT = {
    "type": "object",
    "additionalProperties": False,
    "required": ["at", "block", "value"],
    "oneOf": [{"required": ["parameter"]}, {"required": ["input"]}],
    "properties": {
        "at": _number,
        "block": {"type": "string"},
        "parameter": {"type": "string"},
        "input": {"type": "string"},
        "value": {},
    },
}

RECORD = {
    "oneOf": [
        {"const": "all"},
        {"type": "array", "items": {"type": "string"}},
        {
            "type": "object",
            "additionalProperties": False,
            "properties": {
                "signals": {"oneOf": [{"const": "all"},
                                      {"type": "array", "items": {"type": "string"}}]},
                "every": {"type": "integer", "minimum": 1},
            },
        },
    ],
}

GROUP = {
    "type": "object",
    "additionalProperties": False,
    "required": ["blocks"],
    "properties": {
        "blocks": {"type": "array", "items": {"type": "string"}, "minItems": 1},
        "weights": {"type": "object", "additionalProperties": {"type": ["number", "string"]}},
        "storage": {"type": "array", "items": {"oneOf": [
            {"type": "string"},
            {"type": "object", "additionalProperties": False, "required": ["signal"],
             "properties": {"signal": {"type": "string"},
                            "weight": {"type": ["number", "string"]}}}]}},
        # Names of group check kinds: which exist is the audit's to say (a registry in
        # cosim.energy.checks, above this package), so build_spec checks them.
        "checks": {"type": "array", "items": {"type": "string"}},
        "description": {"type": "string"},
    },
}

AUDIT = {
    "type": "object",
    "additionalProperties": False,
    "properties": {
        "groups": {"type": "object", "additionalProperties": GROUP},
        "tolerances": {
            "type": "object",
            "additionalProperties": False,
            "properties": {
                "coupling": {"type": "number", "minimum": 0},
                "balance": {"type": "number", "minimum": 0},
                "bonds": {"type": "object", "additionalProperties": {"type": "number",
                                                                     "minimum": 0}},
                "blocks": {"type": "object", "additionalProperties": {"type": "number",
                                                                      "minimum": 0}},
            },
        },
    },
}

SWEEP = {
    "type": "object", "additionalProperties": False,
    "properties": {
        "description": {"type": "string"},
        "grid": {"type": "object", "additionalProperties": {"type": "array", "minItems": 1}},
        "ranges": {"type": "object", "additionalProperties": {
            "type": "array", "items": _number, "minItems": 2, "maxItems": 2}},
        "random": {"type": "integer", "minimum": 1},
        "seed": {"type": "integer", "minimum": 0},
    },
}

DIAGRAM = {
    "type": "object",
    "additionalProperties": False,
    "required": ["time", "blocks"],
    "properties": {
        "description": {"type": "string"},
        "include": {"oneOf": [{"type": "string"}, {"type": "array", "items": {"type": "string"}}]},
        "time": {
            "type": "object",
            "additionalProperties": False,
            "required": ["stop", "step"],
            "properties": {"start": _number, "stop": _number, "step": _positive},
        },
        "algorithm": {"enum": list(ALGORITHMS)},
        "engine": {"enum": list(ENGINES)},
        "blocks": {"type": "object", "minProperties": 1, "additionalProperties": BLOCK,
                   "propertyNames": {"pattern": r"^[A-Za-z_][A-Za-z0-9_]*$"}},
        "connections": {"type": "array", "items": CONNECTION},
        "bonds": {"type": "array", "items": BOND},
        "coupling": COUPLING_SECTION,
        "record": RECORD,
        "events": {"type": "array", "items": EVENT},
        "audit": AUDIT,
        # Which recorded signals the report plots: auto (the default: every recorded
        # output, unless a block report draws panels of its own), all, none, or names.
        "report": {"type": "object", "additionalProperties": False, "properties": {
            "signals": {"oneOf": [{"enum": ["auto", "all", "none"]},
                                  {"type": "array", "items": {"type": "string"},
                                   "minItems": 1}]}}},
        "sweep": SWEEP,
    },
}

#: Section name -> the JSON Schema of its value: the top-level sections applications add.
SECTIONS: Registry[dict] = Registry("diagram section")


def register_section(name: str, schema: dict) -> dict:
    """Accept a top-level section ``name:`` in every diagram, its value checked by ``schema``.

    A sub-schema with ``anyOf`` may carry a ``title`` and a ``description``: a
    value that matches none of the alternatives is then reported as
    "TITLE KEY is VALUE", with the description as the hint.
    """
    return SECTIONS.register(name, schema)


def diagram_schema() -> dict:
    """:data:`DIAGRAM` with every registered section (loads the plugins on first use)."""
    return {**DIAGRAM, "properties": {**DIAGRAM["properties"], **SECTIONS}}


def _schema_at(path: tuple) -> dict:
    """The sub-schema that describes the value at a YAML path (best effort)."""
    schema: dict = diagram_schema()
    for key in path:
        if "properties" in schema and key in schema["properties"]:
            schema = schema["properties"][key]
        elif isinstance(key, int) and "items" in schema:
            schema = schema["items"]
        elif isinstance(schema.get("additionalProperties"), dict):
            schema = schema["additionalProperties"]
        else:
            return {}
    return schema


def allowed_keys(path: tuple) -> list[str]:
    """Keys the schema allows in the mapping at ``path``."""
    return list(_schema_at(path).get("properties", {}))


def _describe(error: jsonschema.ValidationError) -> tuple[str, str | None, tuple]:
    """Turn one schema error into (message, suggestion, path of the culprit)."""
    path = tuple(error.absolute_path)
    if error.validator == "additionalProperties":
        allowed = list(error.schema.get("properties", {}))
        extra = [k for k in error.instance if k not in allowed]
        key = extra[0] if extra else "?"
        hint = did_you_mean(key, allowed) or f"allowed keys: {choices(allowed)}"
        return f"unknown key {shown_name(key)}", hint, path + (key,)
    if error.validator == "required":
        hint = ("give it in the YAML or with --set time.KEY=VALUE (an SSP or OSP-IS file "
                "may not say it)".replace("KEY", str(error.message).split("'")[1])
                if path == ("time",) and "'" in error.message else None)
        return error.message.replace("is a required property", "is required here"), hint, path
    if error.validator == "propertyNames" or "propertyNames" in error.schema_path:
        return (f"block name {shown(error.instance)} is not an identifier",
                "use letters, digits and underscores, starting with a letter",
                path + (error.instance,))
    if error.validator in ("exclusiveMinimum", "minimum"):
        return f"{shown(error.instance)} must be > 0" if error.validator == "exclusiveMinimum" \
            else f"{shown(error.instance)} is below the minimum {error.validator_value}", None, path
    in_port_ref = path and (path[-1] in ("from", "to") or
                            (len(path) >= 2 and path[-2] == "between"))
    if error.validator == "pattern" and in_port_ref:
        return (f"{shown(error.instance)} is not a port reference",
                "write it as BLOCK.PORT, e.g. plant.F or arm.q[0]", path)
    if error.validator == "enum":
        hint = did_you_mean(str(error.instance), [str(v) for v in error.validator_value])
        return (f"{shown(error.instance)} is not one of {error.validator_value}", hint, path)
    if error.validator == "oneOf" and path and path[-1] == "record":
        return ("record must be 'all', a list of signals, or a mapping with "
                "'signals' and 'every'", None, path)
    if error.validator == "oneOf" and len(path) == 2 and path[0] == "events":
        return ("an event sets exactly one of 'parameter' or 'input'", None, path)
    if error.validator == "anyOf" and "description" in error.schema and path:
        return (f"{error.schema.get('title', 'value')} {path[-1]} is {shown(error.instance)}",
                error.schema["description"], path)
    if error.validator == "type":
        return (f"expected {error.validator_value}, got {type(error.instance).__name__} "
                f"{shown(error.instance)}", None, path)
    return error.message, None, path


def check_schema(doc: LocatedDoc) -> list[Problem]:
    """Check the structure of a diagram document.

    Returns
    -------
    list of Problem
        One per structural mistake, located; empty when the shape is right.
    """
    validator = jsonschema.Draft202012Validator(diagram_schema())
    problems = []
    if not isinstance(doc.data, dict):
        return [Problem("a diagram must be a mapping with 'time' and 'blocks'",
                        doc.where(()))]
    errors = sorted(validator.iter_errors(doc.data), key=lambda e: list(map(str, e.absolute_path)))
    for error in errors:
        message, hint, path = _describe(error)
        problems.append(Problem(message, doc.where(path), path, hint))
    return problems


def without_unknown_keys(doc: LocatedDoc) -> LocatedDoc | None:
    """A copy of ``doc`` without the keys the schema does not know, if that is all that
    is wrong with it (then the later stages can still check the rest); else None."""
    if not isinstance(doc.data, dict):
        return None
    validator = jsonschema.Draft202012Validator(diagram_schema())
    unknown = []
    for error in validator.iter_errors(doc.data):
        if error.validator != "additionalProperties":
            return None
        allowed = error.schema.get("properties", {})
        unknown += [tuple(error.absolute_path) + (k,) for k in error.instance
                    if k not in allowed]
    data = copy.deepcopy(doc.data)
    for path in unknown:
        parent = data
        for key in path[:-1]:
            parent = parent[key]
        parent.pop(path[-1], None)
    stripped = LocatedDoc(data, dict(doc.locations), doc.file)
    return stripped if not check_schema(stripped) else None


def block_source_problems(doc: LocatedDoc) -> list[Problem]:
    """Each block must say exactly what it is: ``type:`` or ``fmu:``."""
    problems = []
    for name, spec in (doc.data.get("blocks") or {}).items():
        if not isinstance(spec, dict):
            continue
        given = [k for k in ("type", "fmu") if k in spec]
        path = ("blocks", name)
        if not given:
            problems.append(Problem("block has neither 'type' nor 'fmu'", doc.where(path), path,
                                    "add 'type: NAME' for a native block or 'fmu: PATH'"))
        elif len(given) > 1:
            problems.append(Problem("block has both 'type' and 'fmu'", doc.where(path), path,
                                    "keep one of them"))
    return problems

