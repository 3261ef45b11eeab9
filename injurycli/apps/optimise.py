"""Injury as an optimisation criterion: tune a falling character's PD gains to lower D_AVG.

``python -m injurycli.apps.optimise --out docs/optimise`` takes the fall study's
CMU humanoid (:class:`injurycli.apps.study.FallSimulator`: low-gain PD control
holding the T-pose, 0.3 ms steps) and searches the PD stiffness ``kp`` and
damping ``kd`` (in log10, from the paper's kp = 10, kd = 2) for the pair that
minimises the mean D_AVG over a few falls from fixed random initial
conditions. Every evaluation simulates the falls and scores them in one
:func:`injurycli.score_batch` call. The optimiser is a plain Nelder-Mead
simplex (:func:`nelder_mead`), so the example needs nothing beyond the
``study`` extra; it writes ``iterations.csv`` and ``davg_vs_iteration.png``
(the score of every evaluation and the best so far, per iteration).

What it shows is the paper's second use: the score is a smooth enough
objective for a derivative-free optimiser over a handful of rollouts.
"""

from __future__ import annotations

import csv
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from injurycli.apps.study import KD, KP, TIMESTEP, Fall, FallSimulator, draw_falls
from injurycli.core.errors import InjuryError

HEIGHTS = (1.5, 2.5)
"""Initial centre-of-mass heights of the falls, m: lower than the study's, for short runs."""


@dataclass
class Evaluation:
    """One evaluation of the objective: log10 gains and the mean D_AVG over the falls."""

    iteration: int
    x: tuple[float, ...]
    score: float


@dataclass
class History:
    """Every evaluation, in order, and the best point after each iteration."""

    evaluations: list[Evaluation] = field(default_factory=list)
    best: list[float] = field(default_factory=list)

    def best_point(self) -> Evaluation:
        return min(self.evaluations, key=lambda e: e.score)


def nelder_mead(f: Callable[[np.ndarray], float], x0: Sequence[float], *, step: float = 0.5,
                iterations: int = 20, on_iteration: Callable[[int, np.ndarray, float], None] | None = None
                ) -> tuple[np.ndarray, float]:
    """Minimise ``f`` with the Nelder-Mead simplex (reflection 1, expansion 2, contraction 0.5).

    Parameters
    ----------
    f : callable (d,) -> float
    x0 : (d,) float
        Start; the first simplex adds ``step`` to each coordinate in turn.
    iterations : int
        Simplex updates after the first simplex is evaluated.
    on_iteration : callable, optional
        Called with (iteration, best x, best value) after the start and each update.

    Examples
    --------
    >>> x, fx = nelder_mead(lambda x: (x[0] - 1) ** 2 + (x[1] + 2) ** 2, [0.0, 0.0], iterations=80)
    >>> np.round(x, 3).tolist(), bool(fx < 1e-6)
    ([1.0, -2.0], True)
    """
    simplex = [np.asarray(x0, dtype=float)]
    simplex += [simplex[0] + step * e for e in np.eye(simplex[0].size)]
    values = [f(x) for x in simplex]
    for it in range(iterations + 1):
        order = np.argsort(values)
        simplex, values = [simplex[i] for i in order], [values[i] for i in order]
        if on_iteration is not None:
            on_iteration(it, simplex[0], values[0])
        if it == iterations:
            break
        centre = np.mean(simplex[:-1], axis=0)
        reflected = centre + (centre - simplex[-1])
        fr = f(reflected)
        if fr < values[0]:
            expanded = centre + 2.0 * (centre - simplex[-1])
            fe = f(expanded)
            simplex[-1], values[-1] = (expanded, fe) if fe < fr else (reflected, fr)
        elif fr < values[-2]:
            simplex[-1], values[-1] = reflected, fr
        else:
            contracted = centre + 0.5 * (simplex[-1] - centre)
            fc = f(contracted)
            if fc < values[-1]:
                simplex[-1], values[-1] = contracted, fc
            else:  # shrink towards the best
                simplex = [simplex[0]] + [simplex[0] + 0.5 * (x - simplex[0]) for x in simplex[1:]]
                values = [values[0]] + [f(x) for x in simplex[1:]]
    return simplex[0], values[0]


def mean_davg(falls: Sequence[Fall], kp: float, kd: float, *, duration: float,
              timestep: float = TIMESTEP) -> float:
    """Mean D_AVG of ``falls`` under PD gains (kp N·m/rad, kd N·m·s/rad), scored in one batch."""
    from injurycli.core.batch import score_batch

    sim = FallSimulator(timestep=timestep, kp=kp, kd=kd)
    runs = [sim.run(fall, duration).inputs() for fall in falls]
    time = runs[0][0]
    stack = lambda group, keys: {  # noqa: E731
        role: {k: (np.stack([getattr(r[group][role], k) for r in runs]) if k in keys
                   else getattr(runs[0][group][role], k)) for k in vars(runs[0][group][role])}
        for role in runs[0][group]}
    segments = stack(1, ("acceleration", "orientation"))
    joints = stack(2, ("force_on_parent", "force_on_child"))
    reports = score_batch(time, segments, joints)
    return float(np.mean([r.aggregates["mean"] for r in reports]))


def optimise(falls: Sequence[Fall], *, iterations: int, duration: float,
             timestep: float = TIMESTEP, progress: Callable[[int], None] | None = None) -> History:
    """Search log10 (kp, kd) from the paper's gains; return every evaluation."""
    history = History()
    state = {"iteration": 0}

    def objective(x: np.ndarray) -> float:
        kp, kd = 10.0 ** np.clip(x, -1.0, 3.5)
        score = mean_davg(falls, float(kp), float(kd), duration=duration, timestep=timestep)
        history.evaluations.append(Evaluation(state["iteration"], tuple(float(v) for v in x), score))
        return score

    def step(it: int, x: np.ndarray, fx: float) -> None:
        history.best.append(fx)
        state["iteration"] = it + 1
        if progress is not None:
            progress(1)

    nelder_mead(objective, [math.log10(KP), math.log10(KD)], iterations=iterations, on_iteration=step)
    return history


def write_outputs(history: History, out: Path, *, plot: bool = True) -> list[Path]:
    """``iterations.csv`` (every evaluation) and, with matplotlib, ``davg_vs_iteration.png``."""
    out.mkdir(parents=True, exist_ok=True)
    table = out / "iterations.csv"
    with table.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["iteration", "kp", "kd", "mean_davg"])
        for e in history.evaluations:
            w.writerow([e.iteration, f"{10 ** e.x[0]:.6g}", f"{10 ** e.x[1]:.6g}", f"{e.score:.6g}"])
    written = [table]
    if plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(6, 3.5))
        ax.plot([e.iteration for e in history.evaluations], [e.score for e in history.evaluations],
                "o", ms=4, alpha=0.5, label="evaluated")
        ax.plot(range(len(history.best)), history.best, "-", lw=2, label="best so far")
        ax.set_xlabel("Nelder-Mead iteration")
        ax.set_ylabel("mean D_AVG over the falls")
        ax.set_title("PD gains of a falling CMU humanoid, tuned for injury")
        ax.legend()
        fig.tight_layout()
        png = out / "davg_vs_iteration.png"
        fig.savefig(png, dpi=100)
        plt.close(fig)
        written.append(png)
    return written


def main(argv: Sequence[str] | None = None) -> None:
    """Command line entry point: ``python -m injurycli.apps.optimise``."""
    import click

    @click.command(context_settings={"help_option_names": ["-h", "--help"]})
    @click.option("--falls", "-n", default=3, show_default=True, type=click.IntRange(1),
                  help="Falls per evaluation (fixed initial conditions).")
    @click.option("--iterations", "-i", default=20, show_default=True, type=click.IntRange(0),
                  help="Nelder-Mead iterations.")
    @click.option("--seed", default=7, show_default=True, help="Seed of the falls' initial conditions.")
    @click.option("--duration", default=1.5, show_default=True, type=click.FloatRange(0, min_open=True),
                  help="Seconds simulated per fall.")
    @click.option("--out", "-o", default="optimise-out", show_default=True,
                  type=click.Path(file_okay=False, path_type=Path), help="Directory for the table and plot.")
    @click.option("--plots/--no-plots", default=True, show_default=True, help="Write the PNG (matplotlib).")
    def cli(falls: int, iterations: int, seed: int, duration: float, out: Path, plots: bool) -> None:
        """Tune the PD gains of a falling CMU humanoid to minimise its mean D_AVG.

        \b
        Examples:
          python -m injurycli.apps.optimise -o docs/optimise
          python -m injurycli.apps.optimise -n 2 -i 2 --duration 0.5   # a smoke run
        """
        try:
            history = optimise(draw_falls(falls, seed, HEIGHTS), iterations=iterations, duration=duration)
            written = write_outputs(history, out, plot=plots)
        except InjuryError as exc:
            raise click.ClickException(str(exc)) from None
        first, best = history.evaluations[0], history.best_point()
        click.echo(f"start kp={10 ** first.x[0]:.4g} kd={10 ** first.x[1]:.4g}: mean D_AVG {first.score:.4f}")
        click.echo(f"best  kp={10 ** best.x[0]:.4g} kd={10 ** best.x[1]:.4g}: mean D_AVG {best.score:.4f} "
                   f"({len(history.evaluations)} evaluations)")
        for p in written:
            click.echo(f"wrote {p}", err=True)

    cli.main(args=list(argv) if argv is not None else None, prog_name="python -m injurycli.apps.optimise")


if __name__ == "__main__":  # pragma: no cover
    main(sys.argv[1:])
