"""Injury scores in Gymnasium's MuJoCo environments, for reinforcement learning.

:class:`InjuryWrapper` wraps one environment, :class:`InjuryVectorWrapper` a
synchronous vector of them. Every physics substep of an environment step is
recorded (:class:`~injurycli.engines.mujoco.MujocoRecorder`) and fed to an
online :class:`~injurycli.Monitor` (a batched one for a vector), so that each
step's ``info["injury"]`` holds the episode's scores so far, equal to scoring
the episode's log offline::

    env = InjuryWrapper(gymnasium.make("Humanoid-v5"), penalty=1.0, refine=6)
    obs, info = env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
    info["injury"]["aggregate"], info["injury"]["regions"]["legs"]

``info["injury"]`` holds ``aggregate`` (the chosen aggregate, D_AVG by
default), ``aggregates``, ``measures`` (id -> value), ``regions`` (region ->
value, NaN where the character has none of its measures) and ``events`` (the
:class:`~injurycli.core.monitor.Event` list of this step: measures and regions
that first reached a level). For a vector, every value is an array over the
sub-environments. It is an :class:`InjuryInfo` mapping: a step only looks at the
monitor's running maxima, and the entries are worked out when first read (a
step whose ``info["injury"]`` is not read costs that look, not a whole
:meth:`~injurycli.Monitor.state`).

With ``penalty`` > 0 the reward of a step loses ``penalty`` times the increase
of the aggregate over that step, so an episode's penalties add up to
``penalty`` times its final score.

Bundled schemas: ``Humanoid-v5`` uses ``gym-humanoid`` (no head, neck or hands
in that model: D_H, D_NC, D_NT, D_WL and D_WR are not available). Other
MuJoCo environments need a schema for their model. The model's 3 ms timestep
is as long as the 3 ms windows: ``refine=k`` divides the timestep by k and
multiplies ``frame_skip`` by k, keeping the environment's ``dt`` (and so its
rewards' time scale) while the physics and the log run k times finer.
"""

from __future__ import annotations

from typing import Any, Callable, Iterator, Mapping

import numpy as np

from injurycli.core.errors import InjuryError, MissingDependencyError
from injurycli.core.monitor import Monitor
from injurycli.engines.mujoco import MujocoRecorder

BUNDLED = {"Humanoid": "gym-humanoid"}
"""Environment name (without version) -> bundled schema."""


def _import_gym() -> Any:
    try:
        import gymnasium
    except ImportError:
        raise MissingDependencyError("gymnasium", "gym", "The Gymnasium wrapper") from None
    return gymnasium


def schema_for(env: Any) -> str:
    """The bundled schema for a Gymnasium environment, by its id's name (``Humanoid-v5``)."""
    spec = getattr(env, "spec", None)
    name = getattr(spec, "name", None) or (spec.id.split("-")[0] if spec is not None else None)
    if name not in BUNDLED:
        raise InjuryError(f"no bundled schema for {getattr(spec, 'id', env)!r} "
                          f"(bundled: {', '.join(BUNDLED)}); pass schema=...", key="schema")
    return BUNDLED[name]


class _Substeps:
    """Record every physics substep of one MuJoCo environment's steps."""

    def __init__(self, env: Any, schema: Any, refine: int) -> None:
        import mujoco

        base = env.unwrapped
        if not hasattr(base, "model") or not hasattr(base, "data"):
            raise InjuryError(f"{type(base).__name__} is not a Gymnasium MuJoCo environment", key="env")
        if not (isinstance(refine, int) and refine >= 1):
            raise InjuryError(f"must be a whole number >= 1, found {refine!r}", key="refine")
        if refine > 1:
            base.model.opt.timestep /= refine
            base.frame_skip *= refine
        self.recorder = MujocoRecorder(base.model, base.data, schema)
        model, data, rec = base.model, base.data, self.recorder

        def simulate(ctrl: Any, n_frames: int) -> None:
            # What MujocoEnv._step_mujoco_simulation does, one recorded substep at a time.
            data.ctrl[:] = ctrl
            rec.step(n_frames)
            mujoco.mj_rnePostConstraint(model, data)

        base._step_mujoco_simulation = simulate

    def take(self) -> tuple[np.ndarray, dict, dict]:
        """The substeps since the last call: time (n,), segments and joints (n, k) by role."""
        rec = self.recorder
        r = rec.arrays()
        rec.clear()
        segments = {role: {"acceleration": r.bodies[s.body]["acceleration"],
                           "orientation": r.bodies[s.body]["orientation"]}
                    for role, s in rec.schema.segments.items()}
        joints = {role: {k: r.joints[s.joint][k] for k in ("force_on_parent", "force_on_child")}
                  for role, s in rec.schema.joints.items()}
        return r.time, segments, joints


class InjuryInfo(Mapping):
    """``info["injury"]``: the episode's scores after a step, worked out when first read.

    Each step looks at the monitor's running maxima only (:meth:`Monitor.state_later`:
    the cost of :meth:`Monitor.state` less the regions, the aggregates and the
    record, about a tenth of a millisecond for one character); the entries are worked out
    from that look the first time one of them is read, at any later time, and are
    the step's. ``events`` costs nothing. With a penalty the aggregate is read every
    step, so every step costs a whole :meth:`Monitor.state`.
    """

    def __init__(self, later: Callable[[], Any], aggregate: str, events: list) -> None:
        self._later, self._aggregate, self._events = later, aggregate, events
        self._entries: dict[str, Any] | None = None

    def _worked_out(self) -> dict[str, Any]:
        if self._entries is None:
            s = self._later()
            self._entries = {"aggregate": s.aggregates[self._aggregate], "aggregates": s.aggregates,
                             "measures": dict(zip(s.ids, np.moveaxis(np.asarray(s.value), -1, 0))),
                             "regions": s.regions, "events": self._events}
        return self._entries

    def __getitem__(self, key: str) -> Any:
        if key == "events":
            return self._events
        return self._worked_out()[key]

    def __iter__(self) -> Iterator[str]:
        return iter(("aggregate", "aggregates", "measures", "regions", "events"))

    def __len__(self) -> int:
        return 5

    def __repr__(self) -> str:
        return f"InjuryInfo({self._worked_out()!r})"


def _info(monitor: Monitor, events: list) -> InjuryInfo:
    return InjuryInfo(monitor.state_later(), monitor.aggregate, events)


def _penalised(reward: Any, before: Any, after: Any, penalty: float) -> Any:
    """``reward - penalty * (after - before)``, an unscored step (NaN) costing nothing."""
    if penalty == 0:
        return reward
    gain = np.nan_to_num(np.asarray(after, dtype=float) - np.nan_to_num(np.asarray(before, dtype=float)))
    return reward - penalty * (gain if np.ndim(gain) else float(gain))


def _make_gym_wrapper() -> type:
    gym = _import_gym()

    class InjuryWrapper(gym.Wrapper):  # type: ignore[misc,name-defined]
        """Add the episode's injury scores to ``info`` each step (and, optionally, a penalty).

        Parameters
        ----------
        env : gymnasium.Env
            A Gymnasium MuJoCo environment (``Humanoid-v5``, or any with ``schema``).
        schema : Schema, str or path, optional
            The character schema; default the bundled one for the environment.
        penalty : float
            Reward penalty per unit increase of the aggregate (0: none).
        refine : int
            Divide the physics timestep by this (``frame_skip`` multiplied).
        **options
            For the monitor: ``aggregate``, ``levels``, ``hic``, ``on_event``.
        """

        def __init__(self, env: Any, schema: Any = None, *, penalty: float = 0.0, refine: int = 1,
                     **options: Any) -> None:
            super().__init__(env)
            self.substeps = _Substeps(env, schema or schema_for(env), refine)
            self.monitor = self.substeps.recorder.new_monitor(**options)
            self.penalty = float(penalty)

        def reset(self, **kwargs: Any) -> tuple[Any, dict]:
            obs, info = self.env.reset(**kwargs)
            self.substeps.take()
            self.monitor.reset()
            self._score = 0.0
            return obs, info

        def step(self, action: Any) -> tuple[Any, Any, bool, bool, dict]:
            obs, reward, terminated, truncated, info = self.env.step(action)
            t, segments, joints = self.substeps.take()
            events = self.monitor.update(t, segments, joints) if t.size else []
            info["injury"] = _info(self.monitor, events)
            if self.penalty:  # (the scores are worked out only when something reads them)
                score = info["injury"]["aggregate"]
                reward = _penalised(reward, self._score, score, self.penalty)
                self._score = score
            return obs, reward, terminated, truncated, info

    return InjuryWrapper


def _make_vector_wrapper() -> type:
    gym = _import_gym()

    class InjuryVectorWrapper(gym.vector.VectorWrapper):  # type: ignore[misc,name-defined]
        """:class:`InjuryWrapper` for a synchronous vector env, with one batched monitor.

        Parameters
        ----------
        env : gymnasium.vector.SyncVectorEnv
            E.g. ``gymnasium.make_vec("Humanoid-v5", 8, vectorization_mode="sync")``
            (an asynchronous vector keeps its environments in other processes,
            out of the recorder's reach).
        schema, penalty, refine, **options
            As for :class:`InjuryWrapper`.

        Notes
        -----
        A sub-environment that was reset by the vector's autoreset in this
        step has no substeps: its character starts over, and its entries are
        NaN until it has two samples.
        """

        def __init__(self, env: Any, schema: Any = None, *, penalty: float = 0.0, refine: int = 1,
                     **options: Any) -> None:
            super().__init__(env)
            envs = getattr(env, "envs", None)
            if envs is None:
                raise InjuryError("needs a synchronous vector env (vectorization_mode='sync')", key="env")
            chosen = schema or schema_for(envs[0])
            self.substeps = [_Substeps(e, chosen, refine) for e in envs]
            self.monitor = self.substeps[0].recorder.new_monitor(batch=len(envs), **options)
            self.penalty = float(penalty)

        def reset(self, **kwargs: Any) -> tuple[Any, dict]:
            obs, info = self.env.reset(**kwargs)
            for s in self.substeps:
                s.take()
            self.monitor.reset()
            self._score = np.zeros(len(self.substeps))
            return obs, info

        def step(self, actions: Any) -> tuple[Any, Any, Any, Any, dict]:
            obs, reward, terminated, truncated, info = self.env.step(actions)
            taken = [s.take() for s in self.substeps]
            fresh = np.array([t.size == 0 for t, _, _ in taken])
            self.monitor.reset(fresh)
            n = max(t.size for t, _, _ in taken)
            events = self.monitor.update(*_stack(taken, n)) if n else []
            self.monitor.reset(fresh)  # the stand-in samples of reset environments are forgotten
            info["injury"] = _info(self.monitor, [e for e in events if not fresh[e.character]])
            if self.penalty:
                score = info["injury"]["aggregate"]
                reward = _penalised(reward, self._score, score, self.penalty)
                self._score = np.where(fresh, 0.0, score)
            return obs, reward, terminated, truncated, info

    return InjuryVectorWrapper


def _stack(taken: list[tuple[np.ndarray, dict, dict]], n: int) -> tuple[np.ndarray, dict, dict]:
    """Every environment's substeps as (B, n, ...) blocks; reset ones get stand-in samples."""
    stand_in = next(x for x in taken if x[0].size == n)

    def rows(i: int) -> tuple[np.ndarray, dict, dict]:
        t, s, j = taken[i]
        if t.size == n:
            return taken[i]
        if t.size:
            raise InjuryError(f"environment {i} took {t.size} substeps, the others {n}", key="env")
        # Zero signals with unit quaternions at increasing times: never scored (reset after).
        _, s0, j0 = stand_in
        zero = lambda group: {r: {k: (np.tile([1.0, 0, 0, 0], (n, 1)) if k == "orientation"  # noqa: E731
                                      else np.zeros_like(v)) for k, v in ch.items()}
                              for r, ch in group.items()}
        return np.arange(n, dtype=float), zero(s0), zero(j0)

    parts = [rows(i) for i in range(len(taken))]
    stack = lambda k: {r: {c: np.stack([p[k][r][c] for p in parts]) for c in parts[0][k][r]}  # noqa: E731
                       for r in parts[0][k]}
    return np.stack([p[0] for p in parts]), stack(1), stack(2)


def __getattr__(name: str) -> Any:
    # The wrappers subclass gymnasium's classes: build them on first use, so that
    # importing this module needs no gymnasium.
    if name == "InjuryWrapper":
        globals()[name] = _make_gym_wrapper()
        return globals()[name]
    if name == "InjuryVectorWrapper":
        globals()[name] = _make_vector_wrapper()
        return globals()[name]
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
