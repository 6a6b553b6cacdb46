"""Selectors over a grid of boxes: each rule off the training boxes, beside the best any rule can do.

For every cell of a grid (``occluded_grasp_agents.grid.Grid``: box extents, density, friction,
each fixed to one value) in one scenario, every selector plays the same deterministic episodes,
and so does every candidate policy alone (``FixedSelector``). An episode counts for the *best of
the candidates* when any candidate alone succeeds from its seed: the ceiling of every rule that
picks one policy per episode and keeps it (a rule's episode is its chosen candidate's episode
from the same seed). A give-up is a failure here; the per-cell ``chosen`` counts say how often
a rule gave up.

``policy-selector grid --scenario ground --grid object_size_z=0.04,0.05 ...`` runs one; ``--png``
draws one heatmap per rule.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Iterable, Mapping, Sequence
from functools import partial
from pathlib import Path
from typing import Any

from occluded_grasp_agents.evaluate import EVAL_SEED_BASE, Rate
from occluded_grasp_agents.grid import Grid, plot_grids
from policy_selector.evaluate import SelectorEpisode, run_scenario, summarize_scenario
from policy_selector.protocol import Policy
from policy_selector.scenarios import scenario_env_id, shared_version
from policy_selector.selector_policy import SelectorPolicy
from policy_selector.selectors import FixedSelector, make_selector

#: The name of the hindsight ceiling in results and plots.
BEST_OF_CANDIDATES = "best of the candidates"


def evaluate_selectors_on_grid(
    policies: Mapping[str, Policy],
    selectors: Sequence[str],
    scenario: str,
    grid: Grid,
    episodes: int,
    *,
    lift: bool = False,
    num_envs: int = 1,
    seed_base: int = EVAL_SEED_BASE,
    env_kwargs: Mapping[str, Any] | None = None,
    log: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Every selector (``SELECTORS`` names) and every candidate alone on every cell of ``grid``.

    Returns a JSON-ready result: per cell, each rule's and each candidate's scenario summary
    (``ScenarioSummary`` fields) with its ``chosen`` counts (``"gave up"`` for give-ups) and
    ``episode_records``, and ``best_of_candidates`` (success, and lift if lifted, of the per-seed
    best candidate).
    """
    if not selectors:
        raise ValueError("selectors is empty: name at least one (see policy_selector.SELECTORS)")
    rules = {name: make_selector(name) for name in selectors}  # unknown names fail before any episode
    env_id = scenario_env_id(scenario, shared_version(policies.values()))
    play = partial(
        run_scenario,
        scenario=scenario,
        episodes=episodes,
        lift=lift,
        seed_base=seed_base,
        env_kwargs=env_kwargs,
        num_envs=num_envs,
    )
    rows = []
    for cell in grid.cells():
        ranges = {name: (value, value) for name, value in cell.items()}
        alone = {n: play(SelectorPolicy(policies, FixedSelector(n)), ranges=ranges) for n in policies}
        by_rule = {name: play(SelectorPolicy(policies, rule), ranges=ranges) for name, rule in rules.items()}
        rows.append(
            {
                "cell": cell,
                "candidates": {name: _summary(scenario, eps) for name, eps in alone.items()},
                "selectors": {name: _summary(scenario, eps) for name, eps in by_rule.items()},
                "best_of_candidates": _best_of(alone.values(), lift),
            }
        )
        if log is not None:
            log(_cell_line(rows[-1]))
    return {
        "scenario": scenario,
        "env_id": env_id,
        "axes": list(grid.names),
        "episodes_per_cell": episodes,
        "first_seed": seed_base,
        "lift": lift,
        "env_kwargs": dict(env_kwargs or {}),
        "candidates": list(policies),
        "selectors": list(selectors),
        "cells": rows,
    }


def _summary(scenario: str, episodes: Sequence[SelectorEpisode]) -> dict[str, Any]:
    """The scenario summary, the ``chosen`` counts, and each episode's seed, choice (with the
    rule's reason: the Q-values, the envelope's verdict) and outcome."""
    chosen = Counter("gave up" if e.chosen is None else e.chosen for e in episodes)
    return {
        **summarize_scenario(scenario, episodes).to_json(),
        "chosen": dict(sorted(chosen.items())),
        "episode_records": [
            {
                "seed": e.seed,
                "chosen": e.chosen,
                "reason": e.reason,
                "success": e.success,
                "lift_success": e.lift_success,
                "final_reward": e.final_reward,
            }
            for e in episodes
        ],
    }


def _best_of(runs: Iterable[Sequence[SelectorEpisode]], lift: bool) -> dict[str, Any]:
    """Per seed, whether any candidate alone succeeded (and lifted): the rules' ceiling."""
    by_seed: dict[int, list[SelectorEpisode]] = {}
    for run in runs:
        for episode in run:
            by_seed.setdefault(episode.seed, []).append(episode)
    success = Rate.of(any(e.success for e in eps) for eps in by_seed.values())
    assert success is not None
    best: dict[str, Any] = {
        "episodes": success.n,
        "success_rate": success.rate,
        "success_ci95": success.ci95,
        "lift_rate": None,
        "lift_ci95": None,
    }
    if lift:
        lifted = Rate.of(any(bool(e.lift_success) for e in eps) for eps in by_seed.values())
        assert lifted is not None
        best.update(lift_rate=lifted.rate, lift_ci95=lifted.ci95)
    return best


def _cell_line(row: Mapping[str, Any]) -> str:
    where = ", ".join(f"{name} {value:g}" for name, value in row["cell"].items())
    parts = [f"{name} alone {s['success_rate']:.0%}" for name, s in row["candidates"].items()]
    parts.append(f"best {row['best_of_candidates']['success_rate']:.0%}")
    parts += [f"{name} {s['success_rate']:.0%}" for name, s in row["selectors"].items()]
    return f"{where}: " + ", ".join(parts)


def format_grid_table(result: Mapping[str, Any]) -> str:
    """Success per cell: each candidate alone, their best, each rule (with its give-ups)."""
    candidates, selectors = result["candidates"], result["selectors"]
    header = [*result["axes"], *(f"{c} alone" for c in candidates), "best of both", *selectors]
    lines = []
    for row in result["cells"]:
        values = [f"{row['cell'][a]:g}" for a in result["axes"]]
        values += [f"{row['candidates'][c]['success_rate']:.0%}" for c in candidates]
        values.append(f"{row['best_of_candidates']['success_rate']:.0%}")
        for name in selectors:
            summary = row["selectors"][name]
            gave_up = summary["chosen"].get("gave up", 0)
            values.append(f"{summary['success_rate']:.0%}" + (f" ({gave_up} gave up)" if gave_up else ""))
        lines.append(values)
    widths = [max(len(r[i]) for r in [header, *lines]) for i in range(len(header))]
    return "\n".join("  ".join(v.ljust(w) for v, w in zip(r, widths, strict=True)) for r in [header, *lines])


def plot_selector_grid(result: Mapping[str, Any], path: Path) -> None:
    """One heatmap per rule and one for the best of the candidates, three to a row."""

    def panel(rule: str | None) -> dict[str, Any]:
        """The rule's cells (``None``: the best of the candidates) in ``plot_grids``' layout."""
        cells = [
            {"cell": row["cell"], **(row["best_of_candidates"] if rule is None else row["selectors"][rule])}
            for row in result["cells"]
        ]
        return {"axes": result["axes"], "lift": result["lift"], "cells": cells}

    panels = [(name, panel(name)) for name in result["selectors"]]
    plot_grids([*panels, (BEST_OF_CANDIDATES, panel(None))], path, per_row=3)
