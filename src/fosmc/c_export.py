"""``fosmc export c``: a config's controller as a self-contained C99 library.

The library is [`fosmc.realtime.RealTimeController`][fosmc.realtime.RealTimeController] of the config, in C: the
same step (estimator, reference, nominal model, law, actuator box) on the same packed vectors. Three parts, written
into one directory:

* ``fosmc_controller.c``: the runtime, the same file for every config (``fosmc/c/``);
* ``fosmc_layout.h``: every offset and code the runtime reads (the layouts of the law's P, L
  and S, of the step's X, of the loop's lp and ls, the codes of methods and kinds), written here
  from fosmc's own enums and layouts, so that the C has no layout of its own to fall out of step;
* ``fosmc_controller.h`` (the API and the state struct, sized for this config) and
  ``fosmc_params.c`` (this config's numbers: exactly the arrays RealTimeController runs on,
  printed to round-trip).

Besides them: ``config.toml`` (the resolved config) and ``export.json`` (what was exported:
law, joints, period, sizes). What the C runtime cannot express is refused before anything is
written ([`ConfigError`][fosmc.errors.ConfigError], one line naming the key).
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Iterable

import numpy as np

from .errors import ConfigError, OutputError

RUNTIME = "fosmc_controller.c"
FILES = (RUNTIME, "fosmc_controller.h", "fosmc_layout.h", "fosmc_params.c", "config.toml", "export.json")
# the fractional operators the runtime has: the streaming ones (the direct methods keep the
# whole history, horizon / h samples per channel, and stop at their design horizon)
C_METHODS = ("soe", "gl", "oustaloup", "gl-window")  # fixed memory: no whole history
NOMINAL_TWO_LINK, NOMINAL_TREE = 0, 1
STEPS_WRAP = 1 << 30  # the step count wraps (keeping the delay line's phase) before a 32-bit long overflows
STATUS = {"FOSMC_OK": 0, "FOSMC_NO_VELOCITY": 1, "FOSMC_NOT_FINITE": 2}


def _law_kernels() -> dict:
    """The built-in kernels by function, with the C runtime's code (LAW_<NAME>)."""
    from .controllers import aftfosmc, asmc, asta, ctc, integral_surface, ntsm, smc, sta

    kernels = [integral_surface.integral_surface_step, integral_surface.implicit_surface_step, aftfosmc.aftfosmc_step,
               aftfosmc.implicit_aftfosmc_step, ctc.ctc_step, smc.smc_step, ntsm.ntsm_step, asmc.asmc_step,
               sta.sta_step, sta.implicit_sta_step, asta.asta_step, asta.implicit_asta_step]
    return {k: (i, k.__name__.removesuffix("_step").upper()) for i, k in enumerate(kernels)}


@dataclass(frozen=True)
class Exported:
    """What ``export_c`` wrote: the directory and the facts of export.json."""

    path: Path
    info: dict


def _layout_constants(n: int) -> list[tuple[str, object]]:
    """(name, value) of every constant the runtime reads, from fosmc's own definitions."""
    from . import estimator as est
    from .controllers import aftfosmc, asmc, asta, blocks, classic, ctc, fractional_smc, implicit, implicit_blocks, ntsm
    from .controllers import integral_surface, options, smc, sta
    from .controllers.layout import HEADER, IO
    from .engines.bundles import LINE_ENTRY, LOOP_STATE, LP_JOINTS, LoopParam
    from .fractional import kernels as fk
    from .fractional.methods import METHODS
    from .models import tree, tree_kernels
    from . import references

    out: list[tuple[str, object]] = [("LAYOUT_HEADER", HEADER)]

    def members(prefix: str, enum_cls) -> None:
        out.extend((f"{prefix}_{m.name}", int(m)) for m in enum_cls)

    members("FSMC_C", fractional_smc.Codes)
    members("FSMC_P", fractional_smc.Params)
    members("FSMC_S", fractional_smc.State)
    members("STEP", fractional_smc.StepSlot)
    members("CLASSIC_P", classic.Params)
    members("CLASSIC_S", classic.State)
    for prefix, slots in (("SURF", integral_surface.SurfaceSlot), ("AFT", aftfosmc.AFTFOSMCSlot),
                          ("CTC", ctc.CTCSlot), ("SMC", smc.SMCSlot), ("NTSM", ntsm.NTSMSlot),
                          ("ASMC", asmc.AdaptiveSMCSlot), ("STA", sta.STASlot), ("ASTA", asta.AdaptiveSTASlot)):
        members(prefix, slots)
    for name in ("E1", "DE1", "E2", "FI", "FD", "W", "TMP", "SHIFT", "SHIFT2"):
        out.append((f"W_{name}", getattr(blocks, name)))
    for name in ("QR", "DQR", "DDQR", "IHAT", "TAU_U", "LO", "HI", "D", "DNEW", "ACTIVE", "GRAD", "RHS", "TANGENT"):
        out.append((f"IW_{name}", getattr(implicit_blocks, name)))
    out.append(("IW_MATRICES", implicit.MATRICES))
    out.extend((f"IP_{name.upper()}", implicit.IMPLICIT_PARAMS.offset(name, 0)) for name in implicit.IMPLICIT_PARAMS.names)
    out += [("PROJECTION_ACCELERATION", implicit_blocks.ACCELERATION), ("PROJECTION_CLIP", implicit_blocks.CLIP)]
    out.extend((f"METHOD_{m.upper().replace('-', '_')}", c) for m, c in METHODS.items())
    out += [("SOE_HEADER", fk.SOE_HEADER), ("SOE_STATE_HEADER", fk.SOE_STATE_HEADER), ("GL_HEADER", fk.GL_HEADER),
            ("OUS_HEADER", fk.OUS_HEADER), ("DIRECT_HEADER", fk.DIRECT_HEADER)]
    out.extend((f"SW_{name.upper()}", i) for i, name in enumerate(options.SWITCHING))
    out.extend((f"EST_{name.upper()}", i) for i, name in enumerate(est.KINDS))
    out += [("INITIAL_Q_VARIANCE_FLOOR", est.INITIAL_Q_VARIANCE_FLOOR), ("INITIAL_DQ_VARIANCE", est.INITIAL_DQ_VARIANCE),
            ("INITIAL_W_VARIANCE", est.INITIAL_W_VARIANCE)]
    out.extend((f"LEVANT_L{i}", float(v)) for i, v in enumerate(est.LEVANT_LAMBDA))
    members("LP", LoopParam)
    out.append(("LP_JOINTS", LP_JOINTS))  # the per-joint blocks of lp: encoder steps, then q's variances
    out.extend((f"LS_{name.upper()}", LOOP_STATE.offset(name, n)) for name in LOOP_STATE.names)
    out.append(("LINE_ENTRY", LINE_ENTRY))
    out.extend((f"IO_{name.upper()}", IO.offset(name, n)) for name in IO.names)
    out += [(f"REF_{name}", getattr(references, name))
            for name in ("EXPONENTIAL", "CONSTANT", "SINUSOID", "QUINTIC", "SPLINE")]
    out += [("NOMINAL_TWO_LINK", NOMINAL_TWO_LINK), ("NOMINAL_TREE", NOMINAL_TREE)]
    for name in ("HEAD", "PARENT", "KIND", "ROT", "POS", "AXIS", "MASS", "FIRST", "INERTIA", "VISCOUS", "COULOMB",
                 "ARMATURE", "SMOOTHING", "STRIDE"):
        out.append((f"TREE_{name}", getattr(tree, name)))
    out.append(("TREE_PRISMATIC", float(tree.PRISMATIC)))
    for name in ("E", "R", "OM", "V", "AL", "AC", "N", "F", "CM", "CH", "CI", "WS"):
        out.append((f"TW_{name}", getattr(tree_kernels, f"_{name}")))
    out.extend((f"LAW_{name}", code) for code, name in _law_kernels().values())
    out.append(("FOSMC_STEPS_WRAP", f"{STEPS_WRAP}L"))
    return out


def _literal(x: float) -> str:
    if math.isnan(x):
        raise ConfigError("a parameter of the controller is NaN; the C runtime would carry it silently")
    if math.isinf(x):
        return "INFINITY" if x > 0 else "-INFINITY"
    text = repr(float(x))  # the shortest text that reads back as the same double
    return text if any(c in text for c in ".e") else text + ".0"


def _array(ctype: str, name: str, values: Iterable, per_line: int = 6) -> str:
    vals = [str(int(v)) for v in values] if ctype == "long" else [_literal(float(v)) for v in values]
    if not vals:  # C99 has no empty arrays; the runtime never reads this element
        vals = ["0"]
    lines = [", ".join(vals[i : i + per_line]) for i in range(0, len(vals), per_line)]
    body = ",\n    ".join(lines)
    return f"const {ctype} {name}[{len(vals)}] = {{\n    {body}\n}};\n"


def _nominal(controller) -> int:
    """NOMINAL_TWO_LINK or NOMINAL_TREE, or a ConfigError."""
    from .models.base import TWO_LINK, compiled_form_of
    from .models.compiled import CompiledModel
    from .models.tree_kernels import tree_mass_bias

    nominal = controller.nominal
    form = compiled_form_of(nominal)
    if form is None:
        raise ConfigError("plant.dynamics = 'engine': the nominal model is evaluated by Pinocchio/MuJoCo from Python; "
                          "the C runtime has the compiled kinematic tree (plant.dynamics = 'compiled')")
    if form.code == TWO_LINK:
        return NOMINAL_TWO_LINK
    tree = nominal if isinstance(nominal, CompiledModel) else getattr(nominal, "tree", lambda: None)()
    if not isinstance(tree, CompiledModel) or tree.kernel is not tree_mass_bias:
        raise ConfigError(f"the nominal model ({type(nominal).__name__}) is a compiled model with a mass_bias kernel of "
                          "its own; the C runtime has the paper arm's closed form and the kinematic tree of URDF/MJCF "
                          "models")
    return NOMINAL_TREE


def _check_law(cfg, controller) -> tuple[int, str]:
    from .controllers.registry import BUILTIN

    kind = cfg.controller.kind
    if kind not in BUILTIN:
        raise ConfigError(f"controller.kind = {kind!r} is a registered law; the C runtime has the built-in laws "
                          f"({', '.join(BUILTIN)})")
    kernels = _law_kernels()
    fn = controller.kernel_function()
    if fn not in kernels:
        raise ConfigError(f"controller.kind = {kind!r} runs {fn.__name__}, which the C runtime does not have")
    op = getattr(controller, "operator", None)
    if op is not None and op.method not in C_METHODS:
        raise ConfigError(f"controller.fractional_method = {op.method!r} keeps the whole history (one sample per "
                          f"period per joint) and stops at its design horizon; the C runtime has the streaming "
                          f"methods {', '.join(map(repr, C_METHODS))}")
    return kernels[fn]


def _header(info: dict, sizes: dict[str, int]) -> str:
    n = info["joints"]
    status = "\n".join(f"#define {k} {v}" for k, v in STATUS.items())
    return f"""/* fosmc_controller.h: the controller of config {info['config']!r} ({info['law']}, {n} joints),
 * exported by fosmc {info['fosmc']}. Generated: re-export instead of editing.
 *
 *     fosmc_state s;                                  the whole state; the caller owns it
 *     fosmc_init(&s);                                 t = 0, the config's initial state
 *     fosmc_step(&s, t, q, dq, tau);                  once per period FOSMC_CONTROL_DT
 *     fosmc_step_ref(&s, t, q, dq, qd, dqd, ddqd, tau);   the reference from the caller's planner
 *
 * q, dq, tau: fosmc_real[FOSMC_N] in the config's joint order (FOSMC_JOINT_NAMES), SI units
 * (rad, rad/s, N m; m, m/s, N for prismatic joints). dq == NULL: the estimator makes it from q.
 * tau is the torque inside the actuator's box; the law's command is s.tau_cmd. Returns
 * FOSMC_OK, FOSMC_NO_VELOCITY (dq == NULL without an estimator: tau = 0, nothing advanced) or
 * FOSMC_NOT_FINITE (the command or the sliding variable is not finite: stop the arm). */
#ifndef FOSMC_CONTROLLER_H
#define FOSMC_CONTROLLER_H

#include <stddef.h>

#ifndef FOSMC_REAL
#define FOSMC_REAL double /* -DFOSMC_REAL=float for a single-precision FPU */
#endif
typedef FOSMC_REAL fosmc_real;
#define FOSMC__KIND_float 1
#define FOSMC__KIND_double 0
#define FOSMC__CAT(a, b) a##b
#define FOSMC__KIND(t) FOSMC__CAT(FOSMC__KIND_, t)
#define FOSMC_IS_FLOAT FOSMC__KIND(FOSMC_REAL)

#define FOSMC_N {n}
#define FOSMC_CONTROL_DT {_literal(info['control_dt'])} /* s: the period the controller was exported for */
#define FOSMC_DELAY {info['delay']} /* sensor.delay, in periods */
#define FOSMC_LAW {info['law_code']} /* {info['kernel']} */
#define FOSMC_REF_KIND {info['reference_code']} /* reference.kind = {info['reference']!r} */
#define FOSMC_NOMINAL {info['nominal_code']} /* {info['nominal']} */
#define FOSMC_ESTIMATOR {info['estimator_code']} /* estimator.kind = {info['estimator']!r} (0: none: dq must be given) */
#define FOSMC_JOINT_NAMES {{{', '.join(json.dumps(j) for j in info['joint_names'])}}}
#define FOSMC_P_SIZE {sizes['P']}
#define FOSMC_L_SIZE {sizes['L']}
#define FOSMC_S_SIZE {sizes['S']}
#define FOSMC_R_SIZE {sizes['R']}
#define FOSMC_NOMINAL_SIZE {sizes['nominal']}
#define FOSMC_LP_SIZE {sizes['lp']}
#define FOSMC_LS_SIZE {sizes['ls']}
#define FOSMC_X_SIZE {sizes['X']}
#define FOSMC_TREE_WORK_SIZE {sizes['tree_work']}

{status}

typedef struct fosmc_state {{
    fosmc_real tau_cmd[FOSMC_N];                 /* the law's command at the last step */
    fosmc_real X[FOSMC_X_SIZE];                  /* the step's inputs and outputs (estimate, reference, M0, b0, s) */
    fosmc_real S[FOSMC_S_SIZE];                  /* the law's state */
    fosmc_real ls[FOSMC_LS_SIZE];                /* the loop's: last torque, estimator, delay line */
    fosmc_real tree_work[FOSMC_TREE_WORK_SIZE];  /* scratch of the nominal model */
    long steps;                                  /* steps taken (wraps at 2^30, keeping the delay line's phase) */
}} fosmc_state;

void fosmc_init(fosmc_state *s);
int fosmc_step(fosmc_state *s, fosmc_real t, const fosmc_real q[FOSMC_N], const fosmc_real *dq,
               fosmc_real tau[FOSMC_N]);
int fosmc_step_ref(fosmc_state *s, fosmc_real t, const fosmc_real q[FOSMC_N], const fosmc_real *dq,
                   const fosmc_real qd[FOSMC_N], const fosmc_real dqd[FOSMC_N], const fosmc_real ddqd[FOSMC_N],
                   fosmc_real tau[FOSMC_N]);
size_t fosmc_state_size(void);
/* what the last step used: the estimate of q and dq, the reference sample q_d, the sliding variable s,
   the three robust-gain estimates (each FOSMC_N long but xi, 3) */
const fosmc_real *fosmc_q_hat(const fosmc_state *s);
const fosmc_real *fosmc_qd(const fosmc_state *s);
const fosmc_real *fosmc_dq_hat(const fosmc_state *s);
const fosmc_real *fosmc_sliding(const fosmc_state *s);
const fosmc_real *fosmc_xi(const fosmc_state *s);

#endif
"""


def _layout_header(n: int) -> str:
    lines = [f"/* fosmc_layout.h: the offsets and codes of fosmc's packed vectors for {n} joints, written by\n"
             " * `fosmc export c` from fosmc's own layouts (the runtime has none of its own). Generated. */",
             "#ifndef FOSMC_LAYOUT_H", "#define FOSMC_LAYOUT_H", ""]
    for name, value in _layout_constants(n):
        text = value if isinstance(value, str) else (_literal(value) if isinstance(value, float) else str(int(value)))
        lines.append(f"#define {name} {text}")
    lines += ["", "#endif", ""]
    return "\n".join(lines)


def _params(info: dict, arrays: dict[str, np.ndarray]) -> str:
    parts = [f"/* fosmc_params.c: the numbers of config {info['config']!r}, exactly the arrays fosmc's\n"
             " * RealTimeController runs on (printed to read back as the same doubles). Generated. */\n",
             "#include <math.h>\n\n#include \"fosmc_controller.h\"\n\n"]
    for name, ctype in (("P", "fosmc_real"), ("L", "long"), ("S0", "fosmc_real"), ("R", "fosmc_real"),
                        ("nominal", "fosmc_real"), ("limit", "fosmc_real"), ("lp", "fosmc_real")):
        parts.append(_array(ctype, f"fosmc_params_{name}", arrays[name]))
        parts.append("\n")
    return "".join(parts)


def prepare(cfg) -> tuple[dict, dict[str, str]]:
    """(export.json facts, {file name: text}) for a loaded config, or a ConfigError for what the
    C runtime cannot express."""
    from . import __version__
    from .build import build_scenario
    from .controllers.layout import IO
    from .engines.bundles import LoopParam, loop_state
    from .estimator import KINDS
    from .models.tree_kernels import _WS
    from .realtime import RealTimeController

    sc = build_scenario(cfg)
    controller = sc.controller
    code, kernel = _check_law(cfg, controller)
    nominal_code = _nominal(controller)
    if not hasattr(sc.reference, "packed"):
        raise ConfigError(f"reference.kind = {cfg.reference.kind!r} has no compiled form; the C runtime evaluates the "
                          "compiled references (or takes the reference from the caller: fosmc_step_ref)")
    arrays = RealTimeController.from_scenario(sc).packed()
    p_nom = arrays.p_nom
    n = controller.n
    spec = sc.spec
    ref_kind = int(arrays.ref_kind)
    info = {
        "config": cfg.name, "fosmc": __version__, "law": cfg.controller.kind, "kernel": kernel.lower(),
        "law_code": code, "discretization": "implicit" if getattr(controller, "implicit", False) else "explicit",
        "joints": n, "joint_names": list(controller.nominal.joint_names), "control_dt": spec.control_dt,
        "delay": spec.sensor.delay, "estimator": KINDS[int(arrays.lp[LoopParam.ESTIMATOR])],
        "estimator_code": int(arrays.lp[LoopParam.ESTIMATOR]),
        "reference": cfg.reference.kind, "reference_code": ref_kind, "nominal_code": nominal_code,
        "nominal": "the paper arm's closed form" if nominal_code == NOMINAL_TWO_LINK else "the kinematic tree",
        "torque_limit": [None if not math.isfinite(v) else float(v) for v in arrays.limit],
    }
    blobs = {"P": arrays.P, "L": arrays.L, "S0": arrays.S0, "R": arrays.R, "nominal": p_nom, "limit": arrays.limit,
             "lp": arrays.lp}
    sizes = {"P": max(arrays.P.size, 1), "L": max(arrays.L.size, 1), "S": max(arrays.S0.size, 1),
             "R": max(arrays.R.size, 1), "nominal": max(p_nom.size, 1), "lp": arrays.lp.size,
             "ls": loop_state(n, spec.sensor.delay).size, "X": IO.size(n),
             "tree_work": n * _WS if nominal_code == NOMINAL_TREE else 1}
    info["sizes"] = sizes
    reals = n + sizes["X"] + sizes["S"] + sizes["ls"] + sizes["tree_work"]
    info["state_bytes"] = 8 * reals + 8  # sizeof(fosmc_state) in double with a 64-bit long (float: 4 * reals + 8)
    files = {RUNTIME: resources.files("fosmc.c").joinpath(RUNTIME).read_text(), "fosmc_controller.h": _header(info, sizes),
             "fosmc_layout.h": _layout_header(n), "fosmc_params.c": _params(info, blobs),
             "config.toml": cfg.to_toml(), "export.json": json.dumps(info, indent=2) + "\n"}
    return info, files


def export_c(cfg, out: str | os.PathLike, *, overwrite: bool = False) -> Exported:
    """Write the C library of ``cfg`` (a Config) into the directory ``out`` in one step: refused
    when ``out`` holds anything unless ``overwrite`` (and then only an earlier export's files)."""
    from .outdir import check_target, is_empty, staged

    target = check_target(out)
    if not is_empty(target):
        if not overwrite:
            raise OutputError(f"--out = {os.fspath(out)!r} already holds files; choose another directory, or pass "
                              "--overwrite to replace an earlier export")
        foreign = sorted(p.name for p in target.iterdir() if p.name not in FILES)
        if foreign:
            raise OutputError(f"--out = {os.fspath(out)!r} holds files that are not a fosmc C export "
                              f"({', '.join(foreign[:5])}); --overwrite only replaces an export's own files")
    info, files = prepare(cfg)
    with staged(target) as tmp:
        for name, text in files.items():
            (tmp / name).write_text(text)
    return Exported(target, info)
