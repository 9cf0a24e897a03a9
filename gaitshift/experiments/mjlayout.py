"""Byte offsets of the few ``mjData`` / ``mjModel`` fields the engine's C control callback reads.

The callback (``engine._control``) is compiled machine code that MuJoCo calls with raw ``mjModel*``
and ``mjData*`` pointers, so it reads fields at fixed byte offsets. Those offsets are written into
the engine as literals (numba caches the compiled callback, and a literal is part of its source);
``check`` recomputes them from MuJoCo's own description of its structs (``mujoco.introspect``) laid
out by ctypes with the C rules, and reads them back on a live MjData. The engine installs the
callback only when every offset agrees, so another MuJoCo build falls back to stepping from Python
instead of reading the wrong memory.
"""
from __future__ import annotations

import ctypes
import functools

import mujoco
import numpy as np

# fields of mjData the callback reads (pointers, except time and the warning array)
DATA_FIELDS = ("time", "warning", "qpos", "qvel", "act", "qacc_warmstart", "ctrl", "userdata",
               "sensordata", "xpos", "xmat", "subtree_com", "actuator_velocity", "actuator_force")
MODEL_FIELDS = ("nuserdata",)

# a model in which every array the callback reads is non-empty, to read the offsets back
_PROBE = """<mujoco><size nuserdata="2"/>
  <worldbody><body><freejoint/><geom size=".1"/><site name="s"/></body></worldbody>
  <actuator><general site="s" dyntype="filter" gear="1 0 0 0 0 0"/></actuator>
  <sensor><framepos objtype="site" objname="s"/></sensor></mujoco>"""

_PRIMITIVE = {"mjtNum": ctypes.c_double, "mjtSize": ctypes.c_int64, "int": ctypes.c_int,
              "size_t": ctypes.c_size_t, "uintptr_t": ctypes.c_size_t, "mjtBool": ctypes.c_ubyte,
              "mjtByte": ctypes.c_ubyte, "uint64_t": ctypes.c_uint64, "float": ctypes.c_float,
              "char": ctypes.c_char, "unsigned int": ctypes.c_uint}


def _ctype(type_name: str) -> type:
    name = type_name.replace("const ", "").strip()
    if name.endswith("*"):
        return ctypes.c_void_p
    if "[" in name:
        base, rest = name.split("[", 1)
        count = 1
        for extent in rest.rstrip("]").split("]["):
            count *= int(extent)
        return _ctype(base) * count
    if name in _PRIMITIVE:
        return _PRIMITIVE[name]
    from mujoco.introspect import structs
    if name in structs.STRUCTS:
        return _struct(name, None)
    if name.startswith("mjt"):  # an enum
        return ctypes.c_int
    raise KeyError(f"no ctypes layout for MuJoCo type {type_name!r}")


@functools.lru_cache(maxsize=None)
def _struct(name: str, upto: tuple[str, ...] | None) -> type:
    """A ctypes Structure of MuJoCo struct ``name``: all its fields, or its fields up to the last
    of ``upto`` (what precedes a field is all its offset depends on)."""
    from mujoco.introspect import structs
    fields = []
    for f in structs.STRUCTS[name].fields:
        fields.append((f.name, _ctype(str(f.type))))
        if upto is not None and set(upto) <= {n for n, _ in fields}:
            break
    return type(f"{name}_layout", (ctypes.Structure,), {"_fields_": fields})


def offsets(struct: str, fields: tuple[str, ...]) -> dict[str, int]:
    """Byte offset of each field of a MuJoCo struct, as C lays it out."""
    layout = _struct(struct, tuple(fields))
    return {f: getattr(layout, f).offset for f in fields}


def check(data_offsets: dict[str, int], model_offsets: dict[str, int]) -> str:
    """'' when the given offsets are this MuJoCo's, else what differs (one line)."""
    try:
        want_d, want_m = offsets("mjData", DATA_FIELDS), offsets("mjModel", MODEL_FIELDS)
    except (KeyError, ImportError, AttributeError, ValueError) as exc:
        return f"cannot lay out mjData with mujoco.introspect ({exc})"
    if want_d != data_offsets or want_m != model_offsets:
        bad = [f for f in DATA_FIELDS if want_d.get(f) != data_offsets.get(f)]
        bad += [f for f in MODEL_FIELDS if want_m.get(f) != model_offsets.get(f)]
        return f"mujoco {mujoco.__version__} lays out {', '.join(bad)} elsewhere"
    # read them back on a live pair, with every array non-empty
    m = mujoco.MjModel.from_xml_string(_PROBE)
    d = mujoco.MjData(m)
    d.time = 1.25
    d.warning[int(mujoco.mjtWarning.mjWARN_BADQACC)].number = 7
    address = d._address
    for f in DATA_FIELDS:
        at = address + data_offsets[f]
        if f == "time":
            ok = ctypes.c_double.from_address(at).value == 1.25
        elif f == "warning":
            ok = ctypes.c_int.from_address(at + 8 * int(mujoco.mjtWarning.mjWARN_BADQACC) + 4).value == 7
        else:
            arr = getattr(d, f)
            ok = arr.size > 0 and ctypes.c_int64.from_address(at).value == np.asarray(arr).ctypes.data
        if not ok:
            return f"mjData.{f} does not read back at byte {data_offsets[f]}"
    if ctypes.c_int64.from_address(m._address + model_offsets["nuserdata"]).value != m.nuserdata:
        return "mjModel.nuserdata does not read back"
    return ""
