"""Running reduced models: batched integration of many parameter points and their measurement."""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np

from ..analysis import gait as gait_analysis
from ..analysis import metrics
from ..errors import GaitshiftError
from . import kik
from .integrate import integrate_lanes
from .models import ReducedModel


@dataclass(frozen=True)
class RunSettings:
    """Time discretisation of one run (model time units)."""

    t_transient: float = 100.0
    """Discarded settling time before measuring."""
    t_measure: float = 100.0
    """Measured window: gait, speed and frequencies are taken over it."""
    dt: float = 0.01
    """RK4 step."""
    sample_dt: float = 0.05
    """Spacing of stored samples in the measured window (events are interpolated between them)."""

    def steps(self, names: Mapping[str, str] | None = None) -> tuple[int, int, int]:
        """(transient steps, measured steps, steps per sample); each ratio must be whole. ``names``:
        the words a message uses for a field (the command line's ``--dt``; the field's own name by
        default)."""
        word = (lambda f: (names or {}).get(f, f))

        def whole(x: float, name: str) -> int:
            n = round(x / self.dt)
            if n < 0 or not math.isclose(n * self.dt, x, rel_tol=1e-9, abs_tol=1e-12):
                if name == "sample_dt":  # not the user's to set: the step must divide it
                    raise GaitshiftError(f"{word('dt')} {self.dt:g} does not divide the samples' spacing {x:g} into "
                                         f"a whole number of steps; use a {word('dt')} that divides it: 0.05, 0.025, 0.01, ...")
                raise GaitshiftError(f"{word(name)} {x:g} is not a whole number of steps of {word('dt')} {self.dt:g}; "
                                     f"use a multiple of it, e.g. {max(1, n) * self.dt:g}")
            return n
        for name in ("t_transient", "t_measure", "dt", "sample_dt"):
            v = getattr(self, name)
            if not math.isfinite(v) or v < 0 or (name != "t_transient" and v == 0):
                raise GaitshiftError(f"{word(name)} must be a positive finite number, got {v:g}")
        return whole(self.t_transient, "t_transient"), whole(self.t_measure, "t_measure"), \
            whole(self.sample_dt, "sample_dt")


@dataclass(frozen=True)
class Batch:
    """Samples of a batch of lanes over the measured window."""

    t: np.ndarray
    """(samples,) model time of each sample."""
    states: np.ndarray
    """(lanes, samples, n_state) in the model's own variables (spec names)."""
    end_state: np.ndarray
    """(lanes, n_state) state at the end of the run."""
    acc: np.ndarray
    """(lanes, n_acc) the kernel's accumulators."""
    acc_samples: np.ndarray
    """(lanes, samples, n_acc) the accumulators at each sample (running sums since the window began)."""
    n_measure: int
    dt: float


def simulate(model: ReducedModel, params: Sequence[Any], state0: np.ndarray,
             settings: RunSettings = RunSettings(), t0: float = 0.0) -> Batch:
    """Integrate every lane (one parameter set and start state each) in one compiled call."""
    state0 = np.atleast_2d(np.asarray(state0, dtype=float))
    if state0.shape != (len(params), len(model.state_names)):
        raise ValueError(f"state0 must be ({len(params)}, {len(model.state_names)}), got {state0.shape}")
    n_tr, n_me, every = settings.steps()
    y = np.ascontiguousarray(model.to_kernel(state0))
    pvec = np.ascontiguousarray(np.stack([model.param_vector(p) for p in params]))
    n_samples = -(-n_me // every)
    samples = np.zeros((len(params), n_samples, y.shape[1]))
    acc = np.tile(np.array(model.acc_init, dtype=float), (len(params), 1))
    acc_samples = np.zeros((len(params), n_samples, acc.shape[1]))
    integrate_lanes(model.kernel_id, y, pvec, settings.dt, n_tr, n_me, every, samples, acc, acc_samples,
                    np.empty((5, y.shape[1])))
    t = t0 + (n_tr + np.arange(n_samples) * every) * settings.dt
    return Batch(t, model.from_kernel(samples), model.from_kernel(y), acc, acc_samples, n_me, settings.dt)


def leg_phases(model: ReducedModel, params: Any, states: np.ndarray) -> np.ndarray:
    """Unwrapped leg phases (samples, legs) of one lane."""
    if isinstance(params, kik.KIKParams):
        if params.phase_source == "hip":
            return kik.phases(states[:, 0], states[:, 1], params)
        return kik.leg_phases(states[:, [2, 4]], states[:, [3, 5]], params)
    return states[:, : len(model.leg_names)]


def measure(model: ReducedModel, params: Any, batch: Batch, lane: int, reference: int = 0) -> dict[str, Any]:
    """Metrics of one lane: gait, relative phases, speed v, stride frequency, duty factors, flight.

    Relative phases are reported against leg ``reference`` (0 = LF / L); the gait templates are
    defined against leg 0, so the classification itself does not depend on it. Means (v, stride
    frequency, duty factors, flight) are over a whole number of leg 0's strides
    (``metrics.stride_window``).
    """
    states = batch.states[lane]
    out: dict[str, Any] = {}
    # a blow-up after the last sample is a divergence too: the end state is the next point's start
    if not (np.all(np.isfinite(states)) and np.all(np.isfinite(batch.end_state[lane]))):
        out.update(gait="diverged", v=math.nan, stride_frequency=math.nan, diverged=True)
        return out
    t = batch.t
    theta = leg_phases(model, params, states)
    onsets = [gait_analysis.stance_onsets(t, theta[:, j]) for j in range(theta.shape[1])]
    cls = gait_analysis.classify(onsets, model.legs)
    window = metrics.stride_window(onsets[0], t[0], t[-1])
    if isinstance(params, kik.KIKParams):
        # a KIK leg is in contact while g(theta) > 0: theta in (pi/2, pi) mod 2 pi
        wrapped = np.mod(theta, 2.0 * np.pi)
        stance = (wrapped > np.pi / 2) & (wrapped < np.pi)
        x_max, x_min = batch.acc[lane, 1], batch.acc[lane, 2]
        out["X_amp"] = float(0.5 * (x_max - x_min))
    else:
        stance = metrics.in_stance(theta)
    out["gait"] = cls.gait
    # acc_samples[:, 0] is the running sum of the per-step speed: its increment over the window
    # divided by the window's steps is the mean over whole strides
    out["v"] = float(metrics.increment_mean(t, batch.acc_samples[lane, :, 0] * batch.dt, window))
    out["stride_frequency"] = metrics.stride_frequency(t, theta, window)
    out["flight"] = metrics.flight_fraction(t, stance, window)
    out["diverged"] = False
    rel = gait_analysis.wrap_phase(cls.relative_phase - cls.relative_phase[reference],
                                      gait_analysis.STORED_DIGITS)
    for name, ph, lock, duty in zip(model.leg_names, rel, cls.locking, metrics.duty_factor(t, stance, window)):
        out[f"phase_{name}"] = float(ph)
        out[f"locking_{name}"] = float(lock)
        out[f"duty_{name}"] = float(duty)
    return out


class ReducedRunner:
    """The sweep's ``PointRunner`` for a reduced model: every lane of a point in one compiled call."""

    def __init__(self, model: ReducedModel, base: Any | None = None,
                 settings: RunSettings = RunSettings()) -> None:
        self.model = model
        self.name = model.name
        self.base = base if base is not None else model.params_cls()
        self.settings = settings
        settings.steps()  # validate once, before any work

    def initial_state(self, rng: np.random.Generator) -> np.ndarray:
        return self.model.initial_state(rng, self.base)

    def perturb(self, state: np.ndarray, rng: np.random.Generator, scale: float) -> np.ndarray:
        return self.model.perturb(state, rng, scale)

    def run_points(self, states: Sequence[np.ndarray], values: Sequence[dict[str, float]]
                   ) -> list[tuple[np.ndarray, dict[str, Any]]]:
        params = [self.model.make_params(self.base, **v) for v in values]
        batch = simulate(self.model, params, np.stack(states), self.settings)
        # a diverged point's end is no start (its non-finite state would carry the divergence down
        # the lane): None, and the sweep restarts the lane fresh
        metrics = [measure(self.model, params[i], batch, i) for i in range(len(params))]
        return [(None if m["diverged"] else batch.end_state[i], m) for i, m in enumerate(metrics)]


def run_single(model: ReducedModel, params: Any, *, seed: int = 0, settings: RunSettings = RunSettings(),
               reference: int = 0) -> tuple[dict[str, Any], Batch]:
    """One run from seeded random leg phases: its metrics and its samples."""
    x0 = model.initial_state(np.random.default_rng(seed), params)
    batch = simulate(model, [params], x0[None], settings)
    return measure(model, params, batch, 0, reference), batch


@dataclass(frozen=True)
class ReducedRunnerSpec:
    """Picklable recipe for a ``ReducedRunner`` (what sweep workers receive)."""

    model: str
    base: Any
    settings: RunSettings = RunSettings()

    def build(self) -> ReducedRunner:
        from .models import get_model
        return ReducedRunner(get_model(self.model), self.base, self.settings)
