"""The paper's fall experiment (§4.1), reproduced with MuJoCo and the CMU humanoid.

``python -m injurycli.apps.study --out study-out`` drops the character N times (30
by default) from centre-of-mass heights uniform in 1.5-4.5 m, turned by random
rotations about the world X and Z axes, with low-gain PD control holding its
initial T-pose (kp = 10 N·m/rad, kd = 2 N·m·s/rad, torques limited to
1000 N·m), a 0.0003 s timestep and 4 s per fall, from a fixed seed. It writes
each fall as a log, scores it, and reports:

- ``trials.csv``: per fall, the height, the two rotations, every aggregate and
  every measure;
- ``summary.csv``: the mean, standard deviation, min and max of every measure
  (the paper's Fig. 5) and the correlation of D_AVG with height;
- ``davg_vs_height.png`` and ``measures.png`` (with the ``plot`` extra).

Differences from the paper's set-up, which used ODE and its own character:

- The character is dm_control's CMU humanoid, whose zero pose has the arms
  stretched out sideways (the T-pose). Its own passive joint springs and
  dampers are removed so that the PD controller is the only joint control,
  as in the paper.
- Contacts are MuJoCo's soft contacts. The paper softened ODE's contacts with
  ERP = 0.5 and CFM = 0.001 "to emulate soft tissue"; the closest MuJoCo knob
  is the contact ``solref`` (time constant, damping ratio). The default here is
  the model's own ``solref = (0.015, 1)``; ``--solref`` changes it for every
  geom. A smaller time constant makes contacts stiffer, the impact shorter and
  every acceleration-based measure larger (rigid contacts give accelerations
  that scale with 1/timestep); README shows numbers for two settings.
  ``--contact paper`` applies the MuJoCo equivalent of the paper's ODE contact
  instead (:func:`paper_solref`, docs/paper-contact.md).
"""

from __future__ import annotations

import csv
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, Sequence

import numpy as np

from injurycli.core import catalogue
from injurycli.core.errors import InjuryError, MissingDependencyError
from injurycli.core.report import Report

KP = 10.0
"""PD stiffness, N·m/rad (paper §4.1)."""
KD = 2.0
"""PD damping, N·m·s/rad (paper §4.1)."""
TORQUE_LIMIT = 1000.0
"""PD torque limit per joint, N·m (paper §4.1)."""
TIMESTEP = 0.0003
"""Integration timestep, s (paper §4.1)."""
DURATION = 4.0
"""Length of each fall, s (paper §4.1)."""
HEIGHTS = (1.5, 4.5)
"""Range of the initial centre-of-mass height, m (paper §4.1)."""
SCHEMA = "cmu-humanoid"
"""The bundled schema of the character."""
PAPER_ERP, PAPER_CFM, PAPER_STEP = 0.5, 0.001, 0.0003
"""The paper's ODE contact: ERP, CFM (m/N per unit impulse rate) at its step (s)."""
CONTACTS = ("model", "paper")
"""``--contact`` settings: the model's own solref, or the paper's spring and damper."""


def ode_spring_damper(erp: float = PAPER_ERP, cfm: float = PAPER_CFM,
                      step: float = PAPER_STEP) -> tuple[float, float]:
    """The contact spring k (N/m) and damper c (N·s/m) that ODE's ERP and CFM stand for.

    ``ERP = h k / (h k + c)``, ``CFM = 1 / (h k + c)`` (ODE manual), so
    ``k = ERP / (h CFM)`` and ``c = (1 - ERP) / CFM`` (docs/paper-contact.md).

    Examples
    --------
    >>> k, c = ode_spring_damper()
    >>> round(k), round(c)
    (1666667, 500)
    """
    return erp / (step * cfm), (1.0 - erp) / cfm


def contact_masses(mj: Any, model: Any, data: Any) -> np.ndarray:
    """Effective mass of each geom's contact, kg: ``3 / tr(J M^-1 J^T)`` at its centre.

    ``J`` is the translational Jacobian at the geom's centre, ``M`` the joint-space
    inertia of the state ``data`` holds (positions only). This is the mass MuJoCo's
    solver puts behind a contact there (the inverse of the constraint's ``A``), averaged
    over directions so that it does not depend on how the body is turned. World geoms: inf.

    Returns
    -------
    (ngeom,) float
    """
    mj.mj_forward(model, data)
    inertia = np.zeros((model.nv, model.nv))
    mj.mj_fullM(model, data, inertia)
    inverse = np.linalg.inv(inertia)
    out = np.full(model.ngeom, np.inf)
    jac = np.zeros((3, model.nv))
    for g in np.flatnonzero(np.asarray(model.geom_bodyid) > 0):
        mj.mj_jac(model, data, jac, None, data.geom_xpos[g], int(model.geom_bodyid[g]))
        out[g] = 3.0 / np.trace(jac @ inverse @ jac.T)
    return out


def paper_solref(mj: Any, model: Any, data: Any) -> np.ndarray:
    """Per-geom ``solref`` equivalent to the paper's ODE contact, (ngeom, 2).

    A negative MuJoCo ``solref = (-K, -B)`` asks each contact for the reference
    acceleration ``-B v - K r`` per unit of its effective mass ``m``: so the paper's
    force spring ``k`` and damper ``c`` (:func:`ode_spring_damper`) are
    ``(-k / m, -c / m)``, with ``m`` the geom's :func:`contact_masses` in the pose
    ``data`` holds (the T-pose). World geoms keep their own (they give way to the
    character's, see :func:`apply_paper_contact`).
    """
    k, c = ode_spring_damper()
    mass = contact_masses(mj, model, data)
    out = np.array(model.geom_solref, dtype=float)
    body = np.isfinite(mass)
    out[body, 0], out[body, 1] = -k / mass[body], -c / mass[body]
    return out


def apply_paper_contact(mj: Any, model: Any, data: Any) -> None:
    """Give every contact of ``model`` the paper's spring and damper, in place.

    Each geom of a body gets :func:`paper_solref` for its effective mass in the pose
    ``data`` holds, and ``solimp``'s ``d0 = dmax`` so that the impedance ``d`` does not
    change with penetration: a contact's violation ``r`` then follows
    ``r'' + d (c/m r' + k/m r) = (1 - d) a0``, the paper's spring and damper on mass
    ``m`` (``d`` = 0.99 for the CMU model). The world's geoms get ``solmix = 0`` so
    that a contact with the floor takes the character's parameters whole; a contact
    between two of the character's geoms averages theirs.
    """
    model.geom_solref[:] = paper_solref(mj, model, data)
    body = np.asarray(model.geom_bodyid) > 0
    model.geom_solimp[body, 0] = model.geom_solimp[body, 1]
    model.geom_solmix[~body] = 0.0


@dataclass(frozen=True)
class Fall:
    """One fall's initial condition.

    Attributes
    ----------
    height : float, m
        Initial height of the whole body's centre of mass above the floor.
    rot_x, rot_z : float, rad
        Rotation of the T-pose about the world X axis, then about world Z.
    """

    height: float
    rot_x: float
    rot_z: float


@dataclass
class Trial:
    """A scored fall."""

    index: int
    fall: Fall
    report: Report
    log: Path | None = None


@dataclass
class StudyResult:
    """All trials of a study and what they add up to."""

    trials: list[Trial] = field(default_factory=list)

    def measure_table(self) -> np.ndarray:
        """(n_trials, n_measures) array of measure values (NaN where unavailable)."""
        return np.array([[_nan(t.report.measures[m].value) for m in catalogue.ids()]
                         for t in self.trials], dtype=float)

    def davg(self) -> np.ndarray:
        """(n_trials,) D_AVG (the mean aggregate) of each trial."""
        return np.array([_nan(t.report.aggregates["mean"]) for t in self.trials])

    def heights(self) -> np.ndarray:
        """(n_trials,) initial centre-of-mass heights, m."""
        return np.array([t.fall.height for t in self.trials])

    def stats(self) -> dict[str, tuple[float, float, float, float, int] | None]:
        """Per measure (and ``D_AVG``): (mean, s.d., min, max, n) over the trials
        where it is available, or None where it never is."""
        table = self.measure_table()
        out: dict[str, tuple[float, float, float, float, int] | None] = {}
        for k, mid in enumerate([*catalogue.ids(), "D_AVG"]):
            col = self.davg() if mid == "D_AVG" else table[:, k]
            col = col[np.isfinite(col)]
            sd = float(col.std(ddof=1)) if col.size > 1 else 0.0
            out[mid] = (float(col.mean()), sd, float(col.min()), float(col.max()), int(col.size)) \
                if col.size else None
        return out

    def correlation(self) -> float:
        """Pearson correlation of D_AVG with the drop height."""
        if len(self.trials) < 2:
            return float("nan")
        return float(np.corrcoef(self.heights(), self.davg())[0, 1])


def _nan(value: float | None) -> float:
    return float("nan") if value is None else float(value)


def draw_falls(n: int, seed: int, heights: tuple[float, float] = HEIGHTS) -> list[Fall]:
    """Random initial conditions: heights uniform in ``heights``, rotations uniform in ±π.

    Examples
    --------
    >>> falls = draw_falls(3, seed=1)
    >>> len(falls), all(1.5 <= f.height <= 4.5 for f in falls)
    (3, True)
    >>> draw_falls(3, seed=1) == falls
    True
    """
    rng = np.random.default_rng(seed)
    h = rng.uniform(heights[0], heights[1], n)
    rx = rng.uniform(-math.pi, math.pi, n)
    rz = rng.uniform(-math.pi, math.pi, n)
    return [Fall(float(a), float(b), float(c)) for a, b, c in zip(h, rx, rz)]


def _mujoco() -> Any:
    try:
        import mujoco
    except ImportError:
        raise MissingDependencyError("mujoco", "study", "The fall study") from None
    return mujoco


def _quat_axis(axis: Sequence[float], angle: float) -> np.ndarray:
    a = np.asarray(axis, dtype=float)
    return np.concatenate([[math.cos(angle / 2)], math.sin(angle / 2) * a / np.linalg.norm(a)])


def _qmul(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    pw, pv, qw, qv = p[0], p[1:], q[0], q[1:]
    return np.concatenate([[pw * qw - pv @ qv], pw * qv + qw * pv + np.cross(pv, qv)])


class FallSimulator:
    """The CMU humanoid, prepared for the paper's falls.

    Parameters
    ----------
    timestep : float, s
    solref : (float, float), optional
        Contact (time constant s, damping ratio) for every geom; the model's
        own when omitted.
    kp, kd, torque_limit : float
        PD gains (N·m/rad, N·m·s/rad) and torque limit (N·m) holding the pose.
    contact : {"model", "paper"}
        ``paper``: the MuJoCo equivalent of the paper's ODE contact
        (:meth:`use_paper_contact`); not with ``solref``.
    """

    def __init__(self, timestep: float = TIMESTEP, solref: tuple[float, float] | None = None,
                 kp: float = KP, kd: float = KD, torque_limit: float = TORQUE_LIMIT,
                 contact: str = "model"):
        from injurycli.engines.models import load_cmu_humanoid

        self.mj = _mujoco()
        self.model = load_cmu_humanoid()
        m = self.model
        m.opt.timestep = timestep
        if solref is not None:
            m.geom_solref[:] = solref
        hinge = np.flatnonzero(m.jnt_type == self.mj.mjtJoint.mjJNT_HINGE)
        self.qpos_index = m.jnt_qposadr[hinge]
        self.dof_index = m.jnt_dofadr[hinge]
        # The PD controller is the only joint control: no passive springs or dampers.
        m.jnt_stiffness[hinge] = 0.0
        m.dof_damping[self.dof_index] = 0.0
        self.kp, self.kd, self.torque_limit = kp, kd, torque_limit
        self.data = self.mj.MjData(m)
        self.root = self.mj.mj_name2id(m, self.mj.mjtObj.mjOBJ_BODY, "root")
        if contact not in CONTACTS:
            raise InjuryError(f"expected one of {', '.join(CONTACTS)}, found {contact!r}", key="contact")
        if contact == "paper":
            if solref is not None:
                raise InjuryError("give either a solref or the paper's contact, not both", key="contact")
            self.mj.mj_resetData(m, self.data)  # the T-pose
            apply_paper_contact(self.mj, m, self.data)

    def reset(self, fall: Fall) -> None:
        """Put the character in its T-pose, turned and lifted as ``fall`` says, at rest."""
        mj, m, d = self.mj, self.model, self.data
        mj.mj_resetData(m, d)
        turn = _qmul(_quat_axis([0, 0, 1], fall.rot_z), _quat_axis([1, 0, 0], fall.rot_x))
        d.qpos[3:7] = _qmul(turn, m.qpos0[3:7])
        mj.mj_kinematics(m, d)
        mj.mj_comPos(m, d)
        d.qpos[2] += fall.height - d.subtree_com[self.root][2]
        mj.mj_forward(m, d)

    def control(self) -> None:
        """Apply the PD torques towards the T-pose (qpos = 0 on every hinge)."""
        d = self.data
        q = d.qpos[self.qpos_index]
        qd = d.qvel[self.dof_index]
        d.qfrc_applied[self.dof_index] = np.clip(-self.kp * q - self.kd * qd,
                                                 -self.torque_limit, self.torque_limit)

    def run(self, fall: Fall, duration: float = DURATION, start: float = 0.0) -> Any:
        """Simulate one fall and return its :class:`MujocoRecorder`.

        Parameters
        ----------
        fall : Fall
        duration : float, s
            Simulated time from the release.
        start : float, s
            Record from this time on (the first part of the fall, in the air,
            is simulated but not logged).
        """
        from injurycli.engines.mujoco import MujocoRecorder
        from injurycli.files.schema import bundled_schemas

        self.reset(fall)
        dt = self.model.opt.timestep
        skip, steps = int(round(start / dt)), int(round(duration / dt))
        for _ in range(skip):
            self.control()
            self.mj.mj_step(self.model, self.data)
        rec = MujocoRecorder(self.model, self.data, bundled_schemas()[SCHEMA],
                             capacity=steps - skip + 1)
        for _ in range(steps - skip):
            self.control()
            rec.step()
        rec.record()
        return rec


def run_study(falls: Iterable[Fall], out: Path | None, *, duration: float = DURATION,
              timestep: float = TIMESTEP, solref: tuple[float, float] | None = None,
              progress: Callable[[int], None] | None = None, jobs: int = 1,
              contact: str = "model") -> StudyResult:
    """Simulate, log and score each fall.

    Parameters
    ----------
    falls : iterable of Fall
    out : path or None
        Directory for the logs (``fall_XX.h5``, float32, gzip); None keeps
        nothing on disk and scores the recorded arrays directly.
    duration, timestep : float, s
    solref : (float, float), optional
        Contact parameters for every geom (see :class:`FallSimulator`).
    contact : {"model", "paper"}
        The model's contacts or the paper's (see :class:`FallSimulator`).
    progress : callable, optional
        Called with 1 after each fall.
    jobs : int
        Falls simulated at once in worker processes (1: in this process). The
        trials are the same, in the same order, whatever the number.
    """
    falls = list(falls)
    if out is not None:
        (out / "logs").mkdir(parents=True, exist_ok=True)
    settings = (out, duration, timestep, solref, contact)
    result = StudyResult()
    if jobs > 1 and len(falls) > 1:
        from concurrent.futures import ProcessPoolExecutor

        from injurycli.cli.jobs import worker_context

        with ProcessPoolExecutor(max_workers=min(jobs, len(falls)), mp_context=worker_context()) as pool:
            trials = pool.map(_trial, range(len(falls)), falls, [settings] * len(falls))
            for trial in trials:
                result.trials.append(trial)
                if progress is not None:
                    progress(1)
        return result
    for i, fall in enumerate(falls):
        result.trials.append(_trial(i, fall, settings))
        if progress is not None:
            progress(1)
    return result


_SIMULATORS: dict[tuple[float, tuple[float, float] | None, str], "FallSimulator"] = {}


def _trial(i: int, fall: Fall,
           settings: tuple[Path | None, float, float, tuple[float, float] | None, str]) -> "Trial":
    """Simulate, log and score fall ``i`` (a simulator kept per process and settings)."""
    from injurycli.api import score_file
    from injurycli.core.scoring import score_arrays

    out, duration, timestep, solref, contact = settings
    sim = _SIMULATORS.get((timestep, solref, contact))
    if sim is None:
        sim = _SIMULATORS[(timestep, solref, contact)] = FallSimulator(timestep=timestep, solref=solref,
                                                                       contact=contact)
    rec = sim.run(fall, duration)
    if out is None:
        time, segments, joints = rec.inputs()
        return Trial(i, fall, score_arrays(time, segments, joints, schema=SCHEMA), None)
    log = out / "logs" / f"fall_{i:02d}.h5"
    rec.save(log, dtype="float32", compression="gzip")
    return Trial(i, fall, score_file(log), log)


def write_tables(result: StudyResult, out: Path) -> tuple[Path, Path]:
    """Write ``trials.csv`` and ``summary.csv`` into ``out``; return their paths."""
    out.mkdir(parents=True, exist_ok=True)
    trials_path, summary_path = out / "trials.csv", out / "summary.csv"
    with trials_path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["trial", "height_m", "rot_x_deg", "rot_z_deg", "D_AVG", "top3", "quadratic",
                    "max", *catalogue.ids()])
        for t in result.trials:
            agg = t.report.aggregates
            w.writerow([t.index, _fmt(t.fall.height), _fmt(math.degrees(t.fall.rot_x)),
                        _fmt(math.degrees(t.fall.rot_z)), _fmt(agg["mean"]), _fmt(agg["top3"]),
                        _fmt(agg["quadratic"]), _fmt(agg["max"]),
                        *(_fmt(t.report.measures[m].value) for m in catalogue.ids())])
    with summary_path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["measure", "mean", "std", "min", "max", "n"])
        for mid, st in result.stats().items():
            w.writerow([mid, *(_fmt(x) for x in st[:4]), st[4]] if st else [mid, "", "", "", "", 0])
        w.writerow(["corr(D_AVG, height)", _fmt(result.correlation()), "", "", "", len(result.trials)])
    return trials_path, summary_path


def _fmt(x: float | None) -> str:
    return "" if x is None or not np.isfinite(x) else f"{x:.6g}"


def write_plots(result: StudyResult, out: Path) -> list[Path]:
    """D_AVG against height, and per-measure means with their spread, as PNG."""
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise MissingDependencyError("matplotlib", "plot", "Plotting the study") from None
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / "davg_vs_height.png", out / "measures.png"]

    fig, ax = plt.subplots(figsize=(6, 4), dpi=110)
    ax.scatter(result.heights(), result.davg(), s=18)
    ax.set_xlabel("initial centre-of-mass height (m)")
    ax.set_ylabel("D_AVG")
    ax.set_title(f"D_AVG against drop height (r = {result.correlation():.3f}, "
                 f"N = {len(result.trials)})")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(paths[0])
    plt.close(fig)

    stats = result.stats()
    fig, ax = plt.subplots(figsize=(8, 4), dpi=110)
    x = np.arange(len(catalogue.ids()))
    mean = [stats[m][0] if stats[m] else 0.0 for m in catalogue.ids()]
    std = [stats[m][1] if stats[m] else 0.0 for m in catalogue.ids()]
    below = np.minimum(std, mean)  # measures are >= 0: keep the bars' spread above zero
    ax.bar(x, mean, yerr=[below, std], capsize=3, color="#4a7ab5")
    ax.axhline(1.0, color="#b33", lw=1, ls="--", label="IARV (1.0)")
    ax.set_xticks(x, catalogue.ids(), rotation=60)
    ax.set_ylabel("mean measure (± 1 s.d.)")
    ax.set_title(f"Mean of each measure over {len(result.trials)} falls")
    ax.legend()
    fig.tight_layout()
    fig.savefig(paths[1])
    plt.close(fig)
    return paths


def main(argv: Sequence[str] | None = None) -> None:
    """Command line entry point: ``python -m injurycli.apps.study``."""
    import click

    @click.command(context_settings={"help_option_names": ["-h", "--help"]})
    @click.option("--trials", "-n", default=30, show_default=True, type=click.IntRange(1),
                  help="Number of falls.")
    @click.option("--seed", default=2012, show_default=True, help="Random seed.")
    @click.option("--out", "-o", default="study-out", show_default=True,
                  type=click.Path(file_okay=False, path_type=Path),
                  help="Directory for logs, tables and plots.")
    @click.option("--duration", default=DURATION, show_default=True, type=click.FloatRange(0, min_open=True),
                  help="Seconds simulated per fall.")
    @click.option("--timestep", default=TIMESTEP, show_default=True,
                  type=click.FloatRange(0, min_open=True), help="Integration timestep, s.")
    @click.option("--solref", nargs=2, type=float, default=None,
                  help="Contact time constant (s) and damping ratio for every geom "
                       "[default: the model's 0.015 1].")
    @click.option("--contact", type=click.Choice(CONTACTS), default="model", show_default=True,
                  help="'paper': the MuJoCo equivalent of the paper's ODE contact (ERP 0.5, "
                       "CFM 0.001 at 0.3 ms), per geom through its effective mass; not with --solref.")
    @click.option("--jobs", "-j", type=click.IntRange(min=1), default=None, metavar="N",
                  help="Simulate N falls at once in worker processes (default: the cores available).")
    @click.option("--plots/--no-plots", default=True, show_default=True,
                  help="Write PNG plots (needs matplotlib).")
    def cli(trials: int, seed: int, out: Path, duration: float, timestep: float,
            solref: tuple[float, float] | None, contact: str, plots: bool, jobs: int | None) -> None:
        """Reproduce the paper's fall experiment and score every fall.

        \b
        Examples:
          python -m injurycli.apps.study                       # 30 falls, 4 s each
          python -m injurycli.apps.study -n 5 --duration 1.5   # a quick look
          python -m injurycli.apps.study --solref 0.005 1      # stiffer contacts
          python -m injurycli.apps.study --contact paper       # the paper's ODE contact
        """
        falls = draw_falls(trials, seed)
        if contact == "paper" and solref is not None:
            raise click.UsageError("--solref and --contact paper both set the contacts: give one")
        try:
            options = dict(duration=duration, timestep=timestep, solref=solref, jobs=jobs or _cores(),
                           contact=contact)
            if sys.stderr.isatty():
                with click.progressbar(length=trials, label="falls", file=sys.stderr) as bar:
                    result = run_study(falls, out, progress=bar.update, **options)
            else:  # a line per fall, so that a log of the run shows it is moving
                done = iter(range(1, trials + 1))
                result = run_study(falls, out, **options,
                                   progress=lambda _: click.echo(f"fall {next(done)}/{trials} scored", err=True))
            written = list(write_tables(result, out))
            if plots:
                written += write_plots(result, out)
        except InjuryError as exc:
            raise click.ClickException(str(exc)) from None
        click.echo(render_summary(result))
        for p in written:
            click.echo(f"wrote {p}", err=True)

    cli.main(args=list(argv) if argv is not None else None, prog_name="python -m injurycli.apps.study")


def _cores() -> int:
    from injurycli.core.cpus import cores
    return cores()


def render_summary(result: StudyResult) -> str:
    """A plain-text table: per-measure mean ± s.d., and the D_AVG-height correlation."""
    lines = [f"{'measure':<8} {'mean':>8} {'sd':>8} {'max':>8}"]
    for mid, st in result.stats().items():
        lines.append(f"{mid:<8} {'n/a':>8}" if st is None
                     else f"{mid:<8} {st[0]:>8.3f} {st[1]:>8.3f} {st[3]:>8.3f}")
    lines.append(f"corr(D_AVG, height) = {result.correlation():.3f} over {len(result.trials)} falls")
    return "\n".join(lines)


if __name__ == "__main__":
    main()
