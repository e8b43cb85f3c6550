"""The closed-loop functions of a design module with the kernel bodies inlined.

``_rhs_into``, ``_control_into``, ``_guard_at``, ``_stops_at`` and
``_signals_into``: the same statements as the separate kernels composed by the NumPy
backend's ``_templates/compose.py`` and ``_templates/signals.py`` (hence the same
floating-point results, bit for bit), but over scalars, so that the step loop creates
no array views.
"""

from __future__ import annotations

from collections.abc import Sequence

from ._printer import RenderedKernel

__all__ = ["fused_source"]


def fused_source(
    rendered: dict[str, RenderedKernel], sizes: dict[str, int], has_disturbance: bool
) -> str:
    """``_rhs_into``, ``_control_into``, ``_guard_at``, ``_stops_at``, ``_signals_into``.

    Parameters
    ----------
    rendered
        The lowered kernels by name (``reference`` may be missing: the NumPy backend).
    sizes
        The size constants of the module (``sizes_of``).
    has_disturbance
        Whether the disturbance kernel is added to the input.

    Notes
    -----
    The same statements as the separate kernels composed by
    ``_templates/compose.py`` (hence the same floating-point
    results, bit for bit), but over scalars: the entries of ``X``, ``d`` and ``p``
    the kernels use are read once at the top, ``r``, ``u``, ``w`` and ``u + w``
    are locals (also stored in the scratch ``wk = [r, u, w, u + w]``, as the
    generic composition leaves them), the derivative goes to ``out[io + i]``. No
    array views are created per evaluation (each view costs two atomic
    reference-count updates in numba, which dominated the step loop), and LLVM
    sees the whole right-hand side at once, with no stores in between that might
    alias the inputs (``sin(x1)`` of the control, the plant and the controller is
    computed once).
    """
    nx, nu, nr = sizes["N_X"], sizes["N_U"], sizes["N_R"]

    def read_as(u_name: str):
        def read(array: str, i: int) -> str:
            if array == "x":
                return f"X_{i}"
            if array == "c":
                return f"X_{nx + i}"
            if array in ("r", "d", "p"):
                return f"{array}_{i}"
            if array == "u":
                return f"{u_name}_{i}"
            raise AssertionError(array)  # pragma: no cover - the specs use only these

        return read

    def block(name, read, write, prefix, indent="    "):
        if name not in rendered:  # no reference kernel (never with the numba backend)
            return [], None
        return rendered[name].inline(read, write, prefix, indent)

    def loads(names: Sequence[str]) -> list[str]:
        """X_i = X[i], d_i = d[i], p_i = p[i] for the entries the blocks read."""
        seen: dict[str, str] = {}
        for name in names:
            if name not in rendered:
                continue
            for _, array, i in rendered[name].unpack:
                if array == "x":
                    seen[f"X_{i}"] = f"X[{i}]"
                elif array == "c":
                    seen[f"X_{nx + i}"] = f"X[{nx + i}]"
                elif array in ("d", "p"):
                    seen[f"{array}_{i}"] = f"{array}[{i}]"

        def order(key: str) -> tuple[str, int]:
            head, _, idx = key.rpartition("_")
            return head, int(idx)

        return [f"    {k} = {seen[k]}" for k in sorted(seen, key=order)]

    bounds = [f"    umin_{i} = u_min[{i}]" for i in range(nu)]
    bounds += [f"    umax_{i} = u_max[{i}]" for i in range(nu)]

    def saturate(indent: str) -> list[str]:
        # _saturate of compose.py: comparisons keep a NaN as NaN. Only scalars inside the
        # branches: an array used in a branch keeps numba's reference counting alive.
        out = []
        for i in range(nu):
            out += [
                f"{indent}if u_{i} < umin_{i}:",
                f"{indent}    u_{i} = umin_{i}",
                f"{indent}elif u_{i} > umax_{i}:",
                f"{indent}    u_{i} = umax_{i}",
            ]
        return out

    r_lines, _ = block("reference", read_as("u"), lambda i: f"r_{i}", "_r")
    ref_lines = r_lines + [f"    wk[{i}] = r_{i}" for i in range(nr)]
    # the control is computed even under a hold (then discarded): the branch is then
    # on scalars only, and LLVM shares sin/cos of the state with the plant and controller
    ctrl_lines, _ = block("control", read_as("u"), lambda i: f"u_{i}", "_u")
    lines = [
        "# ---------------------------------------------------------------------------",
        "# The closed-loop composition with the kernel bodies inlined (generated: the",
        "# statements of the kernels above, over scalars; no array views per evaluation).",
        "# ---------------------------------------------------------------------------",
        "@_isjit(RHS_SIG)",
        "def _rhs_into(t, X, p, d, hold, u_held, u_min, u_max, wk, out, io):",
        '    """X\' = [x\', c\'] at (t, X) into out[io:io + N_X + N_C]; wk = [r, u, w, u + w]."""',
        *loads(("control", "plant_rhs", "controller_rhs")),
        *bounds,
        *(f"    uh_{i} = u_held[{i}]" for i in range(nu)),
        *ref_lines,
        *ctrl_lines,
    ]
    if nu:
        lines += [
            "    if hold:",
            *(f"        u_{i} = uh_{i}" for i in range(nu)),
            "    else:",
            *saturate("        "),
            *(f"    wk[{nr + i}] = u_{i}" for i in range(nu)),
        ]
    if has_disturbance:
        dist_lines, _ = block("disturbance", read_as("u"), lambda i: f"w_{i}", "_w")
        lines += dist_lines
        lines += [f"    wk[{nr + nu + i}] = w_{i}" for i in range(nu)]
        lines += [f"    uw_{i} = u_{i} + w_{i}" for i in range(nu)]
    else:
        lines += [f"    uw_{i} = u_{i}" for i in range(nu)]
    lines += [f"    wk[{nr + 2 * nu + i}] = uw_{i}" for i in range(nu)]
    plant_lines, _ = block("plant_rhs", read_as("uw"), lambda i: f"out[io + {i}]", "_f")
    c_lines, _ = block("controller_rhs", read_as("u"), lambda i: f"out[io + {nx + i}]", "_g")
    lines += [*plant_lines, *c_lines, "", ""]
    ctrl_lines, _ = block("control", read_as("u"), lambda i: f"u_{i}", "_u")
    lines += [
        "@_isjit(CONTROL_SIG)",
        "def _control_into(t, X, d, u_min, u_max, wk, u):",
        '    """u = sat(control(t, x, c, r(t), d)); r(t) into wk[:N_R]."""',
        *loads(("control",)),
        *bounds,
        *ref_lines,
        *ctrl_lines,
        *saturate("    "),
        *(f"    u[{i}] = u_{i}" for i in range(nu)),
        "",
        "",
    ]
    guard_lines, value = block("guard", read_as("u"), None, "_q")
    lines += [
        "@_isjit(GUARD_SIG)",
        "def _guard_at(t, X, d, wk):",
        '    """guard(t, x, c, r(t), d); r(t) into wk[:N_R]."""',
        *loads(("guard",)),
        *ref_lines,
        *guard_lines,
        f"    return {value}",
        "",
        "",
    ]
    stop_lines, _ = block("stops", read_as("u"), lambda i: f"out[{i}]", "_z")
    lines += [
        "@_isjit(STOPS_SIG)",
        "def _stops_at(t, X, out):",
        '    """The stop functions (domain, then user events) at (t, x) into out."""',
        *loads(("stops",)),
        *(stop_lines or ["    pass"]),
        "",
        "",
    ]
    # the signals at a grid point (templates/signals.py over the separate kernels): one
    # function to compile instead of six (each numba compilation costs ~50 ms of fixed
    # work on top of its statements)
    out_lines, _ = block("output", read_as("u"), lambda i: f"Yk[{i}]", "_y")
    err_lines, _ = block("error", read_as("u"), lambda i: f"Ek[{i}]", "_e")
    lyap_lines, lyap = block("lyapunov", read_as("u"), None, "_v")
    lines += [
        "@_isjit(SIGNALS_SIG)",
        "def _signals_into(t, X, p, d, Rk, Yk, Ek, vg):",
        '    """The signals at one grid point: r(t), y, e, and (V, guard) into vg."""',
        *loads(("output", "error", "lyapunov", "guard")),
        *r_lines,
        *(f"    Rk[{i}] = r_{i}" for i in range(nr)),
        *out_lines,
        *err_lines,
        *lyap_lines,
        f"    vg[0] = {lyap}",
        *guard_lines,
        f"    vg[1] = {value}",
        "",
    ]
    return "\n".join(lines) + "\n"
