"""The sweep's ``PointRunner`` for the embodied bodies: one MuJoCo segment per point.

A point continues from the previous point's end state (MuJoCo state, CPG phases, hip targets) with
its phases kicked by the sweep's seeded perturbation; the first point starts from the home pose
with phases drawn from the lane's random stream. A point whose body fell or diverged is recorded as
such, and the next point of that lane restarts from home, its phases drawn from the lane's stream
(``sweep.continuation``; a fall is an outcome, not a crash).

Rows carry the reduced-model axis (``omega``, in reduced units omega_m) beside ``omega_rad_s``, and
the interface columns ``gait`` (from the CPG phases, the reduced model's own definition), ``v``
(forward speed, m/s) and ``stride_frequency`` (Hz), plus the body's own metrics, flattened.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np


@dataclass(frozen=True)
class Fresh:
    """A lane's start before its first point: home pose, phases from this seed."""

    seed: int


@dataclass(frozen=True)
class EmbodiedRunnerSpec:
    """Picklable recipe for an ``EmbodiedRunner`` (what sweep workers receive)."""

    model: str = "quadruped"
    segment_duration: float = 20.0
    """Simulated seconds per point; metrics from the second half (EpisodeConfig.transient)."""
    slow_duration: float = 40.0
    """Seconds per point below ``slow_below`` (strides are slow near locking)."""
    slow_below: float = 0.9
    sigma_ref: float = 0.0
    """> 0: the durations above are seconds at this sigma, and a point whose config has another
    sigma is held sigma_ref / sigma times as long, so lanes that differ in sigma (a fit's candidates)
    hold the same model time (sigma maps one model time unit to 1/sigma s); 0: seconds as given."""
    overrides: dict[str, Any] = field(default_factory=dict)
    """EpisodeConfig fields held fixed (feedback, gains, model_file, ...)."""
    nthread: int = 1
    """Threads of the batch that steps this runner's lanes together (0: every CPU). A local
    worker process runs one thread; a single process running every lane uses every core."""

    def build(self) -> "EmbodiedRunner":
        return EmbodiedRunner(self)

    def seconds(self, omega: float, sigma: float) -> float:
        """Simulated seconds of a point at ``omega`` on a body at ``sigma``."""
        base = self.slow_duration if omega < self.slow_below else self.segment_duration
        return base * self.sigma_ref / sigma if self.sigma_ref > 0.0 else base


def threads_for(executor: str, workers: int | None) -> int:
    """Batch threads per process: every lane in this process on ``workers`` (default every CPU)
    threads for the serial executor; one thread per worker process otherwise."""
    import os
    return (workers or os.cpu_count() or 1) if executor == "serial" else 1


def spec_identity(spec: "EmbodiedRunnerSpec") -> dict[str, Any]:
    """What decides a sweep's numbers, for a point store's identity: the recipe, the complete
    config it resolves to (so a store made under other defaults is not resumed with today's) and
    a hash of the body's MJCF (the thread count does not count: a batch of n gives each lane the
    numbers it gives alone)."""
    from . import episode
    d = dataclasses.asdict(spec)
    d.pop("nthread")
    config = episode.make_config(model=spec.model, **spec.overrides)
    d["config"] = dataclasses.asdict(config)
    d["body_sha256"] = episode.body_digest(config)
    return d


def _flatten(metrics: dict[str, Any], legs: Sequence[str]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in metrics.items():
        if k in ("model", "window_s", "window_strides_s", "mujoco_warnings"):
            continue
        if isinstance(v, dict):
            if k.endswith("_detail"):
                src = k[: -len("_detail")].replace("gait_", "")
                for leg, ph, lock in zip(legs, v.get("relative_phase", []), v.get("locking", [])):
                    out[f"phase_{src}_{leg}"] = ph
                    out[f"locking_{src}_{leg}"] = lock
            else:
                out.update({f"{k}_{kk}": vv for kk, vv in v.items()})
        elif isinstance(v, (list, tuple)):
            out.update({f"{k}_{leg}": vv for leg, vv in zip(legs, v)})
        else:
            out[k] = v
    out["mujoco_warnings"] = sum(metrics.get("mujoco_warnings", {}).values())
    return out


class EmbodiedRunner:
    def __init__(self, spec: EmbodiedRunnerSpec) -> None:
        from . import episode  # mujoco is imported only where a body is simulated
        self._episode = episode
        self.spec = spec
        self.name = f"embodied-{spec.model}"
        self.base = episode.make_config(model=spec.model, record=False, **spec.overrides)
        self.legs = ("LF", "RF", "LH", "RH") if spec.model == "quadruped" else ("L", "R")

    def initial_state(self, rng: np.random.Generator) -> Any:
        return Fresh(int(rng.integers(0, 2**31 - 1)))

    def perturb(self, state: Any, rng: np.random.Generator, scale: float) -> Any:
        if isinstance(state, Fresh):
            return state
        theta = tuple(float(t) for t in np.asarray(state.theta) + rng.normal(0.0, scale, len(state.theta)))
        return dataclasses.replace(state, theta=theta)

    def config_for(self, values: dict[str, float], seed: int) -> Any:
        omega = float(values.get("omega", self.base.omega))
        sigma = float(values.get("sigma", self.base.sigma))
        return self._episode.make_config(self.base, **values, duration=round(self.spec.seconds(omega, sigma), 6),
                                         seed=seed)

    def run_points(self, states: Sequence[Any], values: Sequence[dict[str, float]]
                   ) -> list[tuple[Any, dict[str, Any]]]:
        """Every point (one per lane of this group) in one batch: the lanes step together in C on
        ``nthread`` threads, each with its own numbers (engine.run_batch)."""
        from .engine import run_batch
        configs = [self.config_for(v, s.seed) for s, v in zip(states, values)]
        results = run_batch(configs, [None if isinstance(s, Fresh) else s for s in states],
                            nthread=self.spec.nthread)
        out = []
        for state, cfg, res in zip(states, configs, results):
            fresh = isinstance(state, Fresh)
            end, metrics = res.end_state, res.metrics
            row = _flatten(metrics, self.legs)
            row.update(gait=metrics.get("gait_cpg") or "other", v=metrics.get("forward_speed_m_s"),
                       stride_frequency=metrics.get("stride_frequency_hz"), restarted=fresh)
            bad = metrics.get("fell") or metrics.get("diverged")
            if bad:
                row["gait"] = "fell" if metrics.get("fell") else "diverged"
            # a fall or a divergence ends no start: the sweep restarts the lane fresh, from its own stream
            out.append((None if bad else end, row))
        return out
