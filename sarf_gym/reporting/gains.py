"""What learning buys: each learning agent against the same law on the nominal model, per scenario.

The gain is ``worst-joint metric of the nominal counterpart / worst-joint metric of the learning agent``
(default metric: RMS position error after 1 s), each worst joint taken of the mean over seeds, as in the
benchmark's summary tables. A gain above 1 means the networks improve on the nominal model; below 1, they
make it worse.
"""

from __future__ import annotations

import math
from collections import defaultdict

import numpy as np

__all__ = ["NOMINAL_COUNTERPART", "ROW_FIELDS", "learning_gains", "gains_markdown"]

#: learning agent -> the same control law (gains, k_d) on the nominal model, without networks
NOMINAL_COUNTERPART = {
    "rbf-fuzzy-vsc": "fuzzy-vsc-nominal",
    "rbf-fuzzy-vsc-kd": "fuzzy-vsc-nominal-kd",
    "rbf-fuzzy-vsc-measured": "fuzzy-vsc-nominal",
    "rbf-fuzzy-vsc-ls": "fuzzy-vsc-nominal",
    "rbf-fuzzy-vsc-ls-kd": "fuzzy-vsc-nominal-kd",
}
#: the fields of a benchmark row (``metrics.csv``'s columns), for rows given as tuples
ROW_FIELDS = ("agent", "scenario", "start", "seed", "joint", "metric", "value", "train_seed")


def _as_mapping(row):
    return row if hasattr(row, "keys") else dict(zip(ROW_FIELDS, row))


def learning_gains(rows, metric: str = "rms_error_after_1s") -> list[dict]:
    """Rows ``{agent, nominal, scenario, start, learning, nominal_value, gain}`` for every learning agent of
    :data:`NOMINAL_COUNTERPART` whose counterpart is in ``rows`` too (benchmark rows: mappings with the
    keys of :data:`ROW_FIELDS`, or tuples in that order), in the order the rows first name them."""
    values = defaultdict(list)  # (agent, scenario, start, joint) -> values over seeds
    order = {}
    for row in rows:
        r = _as_mapping(row)
        if r["metric"] != metric:
            continue
        values[(r["agent"], r["scenario"], r["start"], int(r["joint"]))].append(float(r["value"]))
        order.setdefault((r["scenario"], r["start"]), len(order))
        order.setdefault(r["agent"], len(order))

    def worst(agent, scenario, start):
        per_joint = [values.get((agent, scenario, start, j)) for j in (1, 2, 3)]
        if any(v is None for v in per_joint):
            return None
        return max(float(np.mean(v)) for v in per_joint)

    cases = sorted({k for k in order if isinstance(k, tuple)}, key=order.get)
    agents = sorted((a for a in order if isinstance(a, str) and a in NOMINAL_COUNTERPART), key=order.get)
    out = []
    for scenario, start in cases:
        for agent in agents:
            learned, nominal = worst(agent, scenario, start), worst(NOMINAL_COUNTERPART[agent], scenario, start)
            if learned is None or nominal is None:
                continue
            gain = nominal / learned if learned > 0 and math.isfinite(learned) and math.isfinite(nominal) else math.nan
            out.append(
                {
                    "agent": agent,
                    "nominal": NOMINAL_COUNTERPART[agent],
                    "scenario": scenario,
                    "start": start,
                    "learning": learned,
                    "nominal_value": nominal,
                    "gain": gain,
                }
            )
    return out


def gains_markdown(gains: list[dict], metric_label: str = "RMS e after 1 s") -> str:
    """One table per start: scenarios down, one column per learning agent, cells ``gain (learning /
    nominal)``."""
    lines = []
    for start in dict.fromkeys(g["start"] for g in gains):
        rows = [g for g in gains if g["start"] == start]
        agents = list(dict.fromkeys(g["agent"] for g in rows))
        lines += [
            f"**start {start}**: gain = {metric_label} of the same law on the nominal model / that of the "
            "learning agent (worst joint; > 1: learning helps)",
            "",
            "| scenario | " + " | ".join(f"{a} (vs {NOMINAL_COUNTERPART[a]})" for a in agents) + " |",
            "|---|" + "---:|" * len(agents),
        ]
        for scenario in dict.fromkeys(g["scenario"] for g in rows):
            cells = []
            for agent in agents:
                match = [g for g in rows if g["scenario"] == scenario and g["agent"] == agent]
                cells.append(
                    "n/a"
                    if not match
                    else f"{match[0]['gain']:.3g} ({match[0]['learning']:.2e} / {match[0]['nominal_value']:.2e})"
                )
            lines.append(f"| {scenario} | " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)
