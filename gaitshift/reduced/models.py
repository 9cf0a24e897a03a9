"""The registry of reduced models: parameters, kernel-state conversions and compiled runners.

One ``ReducedModel`` per model joins its numpy reference (rhs), its compiled kernel and the
conversions between the user's state (the spec's variables) and the kernel's state.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from ..errors import GaitshiftError
from . import biped, kernels, kik, quadruped


def _to_kernel_cpg(n_legs: int) -> Callable[[np.ndarray], np.ndarray]:
    def convert(state: np.ndarray) -> np.ndarray:
        theta = state[..., :n_legs]
        return np.concatenate([theta, np.cos(theta), np.sin(theta), state[..., n_legs:]], axis=-1)
    return convert


def _from_kernel_cpg(n_legs: int) -> Callable[[np.ndarray], np.ndarray]:
    def convert(y: np.ndarray) -> np.ndarray:
        return np.concatenate([y[..., :n_legs], y[..., 3 * n_legs:]], axis=-1)
    return convert


def _identity(x: np.ndarray) -> np.ndarray:
    return np.array(x, dtype=float, copy=True)


@dataclass(frozen=True)
class ReducedModel:
    name: str
    """Registry name used by the CLI (``reduced-quadruped``, ...)."""
    params_cls: type
    state_names: tuple[str, ...]
    leg_names: tuple[str, ...]
    legs: str
    """Leg layout for the gait classifier: 'quadruped' or 'biped'."""
    rhs: Callable[[np.ndarray, Any], np.ndarray]
    kernel_id: int
    """Model id for the compiled dispatchers (kernels.QUADRUPED, ...)."""
    to_kernel: Callable[[np.ndarray], np.ndarray]
    from_kernel: Callable[[np.ndarray], np.ndarray]
    acc_init: tuple[float, ...]
    sweep_default: str
    """The parameter a sweep varies when the user names none (omega; k for KIK)."""

    @property
    def is_kik(self) -> bool:
        return self.params_cls is kik.KIKParams

    @property
    def param_names(self) -> tuple[str, ...]:
        return tuple(f.name for f in dataclasses.fields(self.params_cls))

    @property
    def settable_names(self) -> tuple[str, ...]:
        """Names accepted by ``make_params``: the fields plus aliases (KIK's k = k_x = k_y)."""
        return self.param_names + (("k",) if self.is_kik else ())

    def make_params(self, base: Any | None = None, **values: Any) -> Any:
        """Parameters from defaults (or ``base``) with ``values`` set; validated."""
        unknown = [k for k in values if k not in self.settable_names]
        if unknown:
            raise GaitshiftError(
                f"unknown parameter {unknown[0]!r} for {self.name}; valid: {', '.join(self.settable_names)}")
        if "k" in values:
            if {"k_x", "k_y"} & set(values):  # which would win is not the user's to guess
                raise GaitshiftError("k sets both k_x and k_y (KIK's alias); give k alone, or k_x and k_y")
            values["k_x"] = values["k_y"] = values.pop("k")
        params = dataclasses.replace(base if base is not None else self.params_cls(), **values)
        validate(params)
        return params

    def loads_of(self, state: np.ndarray, params: Any) -> np.ndarray:
        """Leg loads N_i at a state (CPG models)."""
        module = quadruped if self.params_cls is quadruped.QuadrupedParams else biped
        return module.loads(state, params)

    def param_vector(self, params: Any) -> np.ndarray:
        """Kernel parameter vector: numeric fields in order (KIK's phase source as 0 hip / 1 leg, its
        phase offset as its cosine and sine, so the kernel needs no trigonometry)."""
        out: list[float] = []
        for f in dataclasses.fields(params):
            v = getattr(params, f.name)
            if f.name == "phase_source":
                out.append(float(kik.PHASE_SOURCES.index(v)))
            elif f.name == "phase_offset":
                out += [math.cos(v), math.sin(v)]
            else:
                out.append(float(v))
        return np.array(out)

    def initial_state(self, rng: np.random.Generator, params: Any = None) -> np.ndarray:
        """Seeded random leg phases (symmetric starts stay symmetric), trunk at rest.

        KIK starts from a small random hip sway and legs at rest; where the legs' phases are their own
        (``params.phase_source == "leg"``), the legs start displaced too (drawn after the sway, so the
        hip-sway starts are as before): a leg at its rest point has no phase, and from there it would
        never be pushed, so "the body comes to rest" would be the start's, not the model's.
        """
        state = np.zeros(len(self.state_names))
        if self.is_kik:
            state[:2] = rng.normal(0.0, 0.1, 2)
            if getattr(params, "phase_source", "hip") == "leg":
                state[2:6] = rng.normal(0.0, 0.1, 4)
        else:
            state[: len(self.leg_names)] = rng.uniform(0.0, 2.0 * np.pi, len(self.leg_names))
        return state

    def perturb(self, state: np.ndarray, rng: np.random.Generator, scale: float) -> np.ndarray:
        """The state plus Gaussian noise of standard deviation ``scale`` on every variable but Y."""
        noise = rng.normal(0.0, scale, state.shape)
        if self.is_kik:
            noise[..., 6] = 0.0  # distance travelled is bookkeeping, not state
        return state + noise


def validate(params: Any) -> None:
    """Raise GaitshiftError for a parameter set no model can run: NaN/inf, m <= 0, negative rates."""
    for f in dataclasses.fields(params):
        v = getattr(params, f.name)
        if f.name == "phase_source":
            if v not in kik.PHASE_SOURCES:
                raise GaitshiftError(f"phase_source must be one of {', '.join(kik.PHASE_SOURCES)}, got {v!r}")
            continue
        if not isinstance(v, (int, float)) or not math.isfinite(v):
            raise GaitshiftError(f"parameter {f.name} must be a finite number, got {v!r}")
        if f.name == "m" and v <= 0:
            raise GaitshiftError(f"mass m must be positive, got {v}")
        if f.name in ("omega", "b") and v < 0:
            raise GaitshiftError(f"{f.name} must be >= 0, got {v}")
        if f.name.startswith("gamma") and v < 0:
            raise GaitshiftError(f"damping {f.name} must be >= 0, got {v}")
        if f.name.startswith("k_") and v < 0:
            raise GaitshiftError(f"stiffness {f.name} must be >= 0, got {v}")
    if isinstance(params, kik.KIKParams) and (params.k_x <= 0 or params.k_y <= 0):
        raise GaitshiftError("KIK stiffness k_x and k_y must be positive (the phase plane is scaled by sqrt(k))")


MODELS: dict[str, ReducedModel] = {
    "reduced-quadruped": ReducedModel(
        "reduced-quadruped", quadruped.QuadrupedParams, quadruped.STATE_NAMES, quadruped.LEG_NAMES,
        "quadruped", quadruped.rhs, kernels.QUADRUPED, _to_kernel_cpg(4), _from_kernel_cpg(4),
        (0.0,), "omega"),
    "reduced-biped": ReducedModel(
        "reduced-biped", biped.BipedParams, biped.STATE_NAMES, biped.LEG_NAMES,
        "biped", biped.rhs, kernels.BIPED, _to_kernel_cpg(2), _from_kernel_cpg(2),
        (0.0,), "omega"),
    "reduced-kik": ReducedModel(
        "reduced-kik", kik.KIKParams, kik.STATE_NAMES, kik.LEG_NAMES,
        "biped", kik.rhs, kernels.KIK, _identity, _identity,
        (0.0, -np.inf, np.inf), "k"),
}
ALIASES = {"quadruped": "reduced-quadruped", "biped": "reduced-biped", "kik": "reduced-kik"}


def get_model(name: str) -> ReducedModel:
    """Look a model up by registry name or short alias; unknown names list the valid ones."""
    key = ALIASES.get(name, name)
    if key not in MODELS:
        valid = ", ".join(list(MODELS) + list(ALIASES))
        raise GaitshiftError(f"unknown reduced model {name!r}; valid: {valid}")
    return MODELS[key]
