"""The paper's Table 2 (per-second MSE of the M, C and F networks over the 5 s), measured two ways.

- **a priori**: the error of each new sample before the network learns it (``telemetry["prior_mse"]``),
  averaged over each second. This is what an online training log shows, and what the paper seems to
  report.
- **frozen**: the network as it is at the end of the run, scored on every sample of the run, averaged
  over each second: what it has actually learned.

Both are means over the entries each network learns (see :mod:`sarf_gym.agents.rbf_fuzzy_vsc`), in
physical units (kg^2 m^4 for M, and so on).
"""

from __future__ import annotations

import numpy as np

__all__ = ["PAPER_TABLE2", "NETWORKS", "per_second_mse", "table2_rows", "table2_markdown"]

NETWORKS = ("M", "C", "F")

#: The paper's Table 2: second -> {scenario: (M, C, F)}. Its header says "without disturbances and
#: uncertainties" twice; the text makes the second block the disturbed case.
PAPER_TABLE2 = {
    "paper-nominal": {1: (5.41e-6, 4.53e-8, 1.16e-16), 2: (6.27e-8, 4.45e-8, 2.22e-17), 3: (2.49e-8, 7.92e-8, 8.88e-17),
                      4: (1.56e-8, 3.33e-8, 3.05e-17), 5: (2.85e-8, 9.74e-8, 8.72e-17)},
    "paper-disturbed": {1: (2.62e-5, 9.21e-8, 3.88e-15), 2: (3.54e-7, 6.55e-8, 3.29e-16), 3: (4.02e-7, 8.22e-8, 1.24e-16),
                        4: (8.23e-7, 5.36e-8, 5.86e-16), 5: (5.14e-7, 1.94e-7, 2.11e-16)},
}


def per_second_mse(t, squared_errors, seconds: int = 5) -> np.ndarray:
    """Mean of ``squared_errors`` over each second ``[k - 1, k)``, k = 1..seconds (NaN where empty)."""
    t = np.asarray(t)
    values = np.asarray(squared_errors, dtype=float)
    out = np.full(seconds, np.nan)
    for k in range(seconds):
        window = (t >= k) & (t < k + 1) & np.isfinite(values)
        if window.any():
            out[k] = values[window].mean()
    return out


def table2_rows(trajectories: dict) -> list[dict]:
    """Rows ``{scenario, second, network, paper, a_priori, frozen}`` from ``{scenario: Trajectory}`` of
    ``rbf-fuzzy-vsc`` runs."""
    rows = []
    for scenario, traj in trajectories.items():
        t = traj.step_times
        for i, net in enumerate(NETWORKS):
            prior = per_second_mse(t, traj.telemetry["prior_mse"][net])
            frozen = per_second_mse(t, traj.extras["frozen_mse"][net])
            for k in range(5):
                rows.append({
                    "scenario": scenario, "second": k + 1, "network": net,
                    "paper": PAPER_TABLE2.get(scenario, {}).get(k + 1, (np.nan,) * 3)[i],
                    "a_priori": prior[k], "frozen": frozen[k],
                })
    return rows


def table2_markdown(rows: list[dict]) -> str:
    """One table per scenario: seconds down, (paper, a priori, frozen) for M, C, F across."""
    lines = []
    for scenario in dict.fromkeys(r["scenario"] for r in rows):
        lines += [f"**{scenario}**", "",
                  "| s | " + " | ".join(f"{n} paper | {n} a priori | {n} frozen" for n in NETWORKS) + " |",
                  "|---|" + "---|" * (3 * len(NETWORKS))]
        for second in range(1, 6):
            cells = []
            for net in NETWORKS:
                (row,) = [r for r in rows if r["scenario"] == scenario and r["second"] == second and r["network"] == net]
                cells += [f"{row['paper']:.2e}", f"{row['a_priori']:.2e}", f"{row['frozen']:.2e}"]
            lines.append(f"| {second} | " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)
