"""The ``paper:`` section of a diagram: what the paper an experiment reproduces reports.

Besides what the run needs, a diagram (an experiment) may state what the paper it
reproduces reports, for the run's report to compare against (the paper
comparison of :mod:`cosim.teleop.paper_comparison`); the simulation ignores it::

    paper:
      figure: Fig. 7                 # named in the comparison's caption
      description: 35 ms delay       # optional, shown with the table
      controller: controller         # optional: the LeeLiController the claims are about
      contact_end: 9.5               # [s] the human's release (optional)
      after: 2.5                     # [s] start of the settled window (optional)
      window_s: 0.5                  # [s] optional: the instability window
      threshold_fraction: 0.1        # optional: instability threshold, fraction of median
      threshold_min_N: 2.0           # [N] optional: ... and its floor
      onset:                         # optional: compare times since the delay came on
        paper_s: 4.0                 # [s] when the paper's delay switched on
        block: sensing_delay         # the block whose first timed event is ours
      claims:                        # what the paper says, per quantity
        unstable_s: "3.5-6.5 s"      # a number, a text, [lo, hi] or [[t0, t1], ...]
        locked_empty_s: 6.5
        p_off_s: never
        qE_max_deg: 0.5
        force_ratio: 6.4

The claim keys are those of :data:`cosim.teleop.paper_figures.QUANTITIES`
(``unstable_s``, ``locked_empty_s``, ``shape_empty_s``, ``p_off_s``,
``p_final_off_s``, ``qE_max_deg``, ``qE_final_deg``, ``force_ratio``, ``predicted_ratio``); an
unknown one is an error with a did-you-mean. A claim may also be an inequality
text, ``">= 2"``. With ``onset``, the times (``unstable_s``, ``*_empty_s``,
``p_off_s``, ``p_final_off_s``) are compared as times since the delay switched on: the paper's
since ``onset.paper_s``, ours since the first timed event on ``onset.block``
(the onsets differ: the paper's operator switched the delay on when the contact
had settled, ours at a fixed time). The other options are the arguments of
:func:`cosim.teleop.paper_figures.paper_figures` of the same name. Like every
mapping, a ``paper:`` section merges over an included file's: claims the
including file does not restate are inherited. The teleop plugin registers
:data:`PAPER_SECTION` (:func:`cosim.diagram.schema.register_section`).
"""

from __future__ import annotations

from cosim.teleop.paper_figures import KEYS

_number = {"type": "number"}

#: What a paper says a quantity is: a number, a text, [lo, hi] or intervals [[t0, t1], ...].
CLAIM = {"title": "claim",
         "description": "write a number, a text, [lo, hi] or a list of [t0, t1] intervals",
         "anyOf": [
             {"type": ["number", "string", "null"]},
             {"type": "array", "items": _number, "minItems": 2, "maxItems": 2},
             {"type": "array", "items": {"type": "array", "items": _number, "minItems": 2,
                                         "maxItems": 2}},
         ]}

#: The JSON Schema of the ``paper:`` section.
PAPER_SECTION = {
    "type": ["object", "null"],   # null: drop a section an included file has
    "additionalProperties": False,
    "properties": {
        "figure": {"type": "string"},
        "description": {"type": "string"},
        "controller": {"type": "string"},
        "contact_end": _number,
        "after": _number,
        "window_s": {"type": "number", "exclusiveMinimum": 0},
        "threshold_fraction": {"type": "number", "minimum": 0},
        "threshold_min_N": {"type": "number", "minimum": 0},
        "onset": {"type": "object", "additionalProperties": False,
                  "required": ["paper_s", "block"],
                  "properties": {"paper_s": _number, "block": {"type": "string"}}},
        "claims": {"type": "object", "additionalProperties": False,
                   "properties": {key: CLAIM for key in KEYS}},
    },
}
