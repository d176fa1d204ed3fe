"""The generated RK4 loop of the crane on a vessel: the source of its stepping, statistics
and kept states (:func:`_rollout_source`), and the names and columns it shares with
:class:`bgcrane.offshore.vessel_rollout.VesselRollout`, whose traced ``base``, ``rhs`` and
``control`` it calls.
"""

from __future__ import annotations

from bgcrane.numerics import codegen
from bgcrane.numerics.integrators import DIVERGENCE_LIMIT

__all__: list[str] = []

#: The base quantities a stage needs, in the order the kernel passes them: the root's origin
#: p, its axes R (rows), the origin's velocity v and the angular velocity ω (world), then ω,
#: α and the origin's acceleration minus gravity in root axes, then the origin's acceleration
#: and α in the world (the heave compensation's feed-forward).
_BASE_NAMES = (
    *(f"p{i}" for i in range(3)),
    *(f"r{i}{j}" for i in range(3) for j in range(3)),
    *(f"vb{i}" for i in range(3)),
    *(f"w{i}" for i in range(3)),
    *(f"wr{i}" for i in range(3)),
    *(f"ar{i}" for i in range(3)),
    *(f"ac{i}" for i in range(3)),
    *(f"aw{i}" for i in range(3)),
    *(f"alw{i}" for i in range(3)),
)

#: The heave compensation's values a kernel takes at run time (AhcController.kernel_parameters).
_CONTROL_PARAMS = ("z_ref", "payout0", "kz", "kv", "feedforward", "lowering",
                   "max_speed", "max_accel", "max_power", "on")  # fmt: skip
#: Columns of the recorded history after q (n) and v (n): the wire's tension [N], stretch [m]
#: and cos of the sway angle; with a controller then its nu efforts, those held over the step
#: the kept state starts (at the last state, the controller's output there).
_AUX_COLS = 3

_HELPERS = ("_maximum", "_minimum", "base", "rhs", "control")
_SIGNATURES = {
    "rollout": (
        "void(f8[::1], i8, i8, i8, i8, f8, f8, f8, f8[:, :, ::1], f8[::1], f8[:, ::1], f8[::1],"
        " f8[::1])"
    )
}


def _rollout_source(n: int, nu: int, ahc: bool, winch: bool) -> list[str]:
    """The RK4 loop over one chunk of steps, in :func:`bgcrane.numerics.integrators.rk4_step`'s
    order (stages at t, t + h/2 (twice) and the next step's start, the efforts of the step's start
    held), the statistics and the kept states updated as it goes.

    The stage times are t_k = k h, t_k + h/2 and t_{k+1} = (k + 1) h, so that the base at the
    end of a step serves the next one's start (three motion evaluations a step, not four,
    and the same at any chunk size); ``rk4_step`` takes t_k + h for the last stage, at most
    one unit in the last place of t apart.

    Args:
        n: coordinates (6, or 7 with a winch). nu: efforts (0: none applied). ahc: the
            controller returns the drive's demand after the efforts. winch: q[n-1] is L₀.
    """
    m = 2 * n
    ys = [f"y{j}" for j in range(m)]
    bn = list(_BASE_NAMES)

    def names(prefix):
        return ", ".join(f"{prefix}{x}" for x in bn)

    ulist = [f"u{i}" for i in range(nu)]
    us = "".join(f", {x}" for x in ulist)
    acc = ", ".join(f"{c}{j}" for j in range(n, m) for c in "f")
    lines = [
        "def rollout(y_in, k0, count, total, stride, half, dt, sixth, tab, par, hist, stats,"
        " y_out):",
        *(f"    y{j} = y_in[{j}]" for j in range(m)),
        "    t_sum, t_max, t_min = stats[0], stats[1], stats[2]",
        "    n_slack, n_snap, prev = stats[3], stats[4], stats[5]",
        "    cos_min, seen = stats[6], stats[7]",
        "    w_v, w_a, w_p, w_lim, w_lo, w_hi = stats[8], stats[9], stats[10], stats[11],"
        " stats[12], stats[13]",
        "    t_ref, d_sum, d_sq = stats[16], stats[17], stats[18]",
        "    e0, e1, e2 = stats[19], stats[20], stats[21]",
        "    lo_m, hi_m = par[0], par[1]",
        *(f"    cp{i} = par[{2 + i}]" for i in range(len(_CONTROL_PARAMS))),
        f"    k_from = par[{2 + len(_CONTROL_PARAMS)}]",
        "    next_keep = ((k0 + stride - 1) // stride) * stride",
        f"    {names('s_')}, = base(k0 * dt, tab)",
        "    for step in range(count + (1 if k0 + count == total else 0)):",
        "        k = k0 + step",
        "        t = k * dt",
    ]
    if nu:
        outs = ", ".join(ulist) + (", dem" if ahc else "")
        cs = ", ".join(f"cp{i}" for i in range(len(_CONTROL_PARAMS)))
        lines.append(f"        {outs}, = control(t, {cs}, {', '.join(ys)}, {names('s_')})")
    lines.append(f"        {acc}, ten, stretch, csw = rhs({', '.join(ys)}{us}, {names('s_')})")
    # The statistics, over the steps from k_from on (a run's stats_from_s: the start-up left
    # out); the first counted step starts the slack/snap count and the σ's shift.
    counted = [
        "taut = 1.0 if stretch > 0.0 else 0.0",
        "if seen == 0.0:",
        "    n_slack += 1.0 - taut",
        "else:",
        "    n_snap += taut * (1.0 - prev)",
        "    n_slack += prev * (1.0 - taut)",
        "prev = taut",
        "t_sum += ten",
        # σ from sums shifted by the first counted step's tension (no cancellation of m g)
        "if seen == 0.0:",
        "    t_ref = ten",
        "d_t = ten - t_ref",
        "d_sum += d_t",
        "d_sq += d_t * d_t",
        "if ten > t_max:",
        "    t_max = ten",
        "if ten < t_min:",
        "    t_min = ten",
        "if csw < cos_min:",
        "    cos_min = csw",
        "seen += 1.0",
    ]
    for i in range(min(nu, 3)):
        counted += [f"if abs(u{i}) > e{i}:", f"    e{i} = abs(u{i})"]
    if winch:
        wv = f"y{m - 1}"
        counted += [
            f"if abs({wv}) > w_v:",
            f"    w_v = abs({wv})",
            f"if abs(ten * {wv}) > w_p:",
            f"    w_p = abs(ten * {wv})",
            f"if y{n - 1} < w_lo:",
            f"    w_lo = y{n - 1}",
            f"if y{n - 1} > w_hi:",
            f"    w_hi = y{n - 1}",
        ]
        if ahc:
            counted += [
                f"if abs(u{nu - 1}) > w_a:",
                f"    w_a = abs(u{nu - 1})",
                f"if dem != u{nu - 1}:",
                "    w_lim += 1.0",
            ]
    lines += ["        if k >= k_from:", *(f"            {x}" for x in counted)]
    if winch:
        lines += [
            f"        if y{n - 1} < lo_m or y{n - 1} > hi_m:",
            "            stats[14] = k",
            "            break",
        ]
    lines += [
        "        if k == next_keep or k == total:",
        "            row = k // stride if k == next_keep else hist.shape[0] - 1",
        "            next_keep += stride",
        *(f"            hist[row, {j}] = y{j}" for j in range(m)),
        f"            hist[row, {m}] = ten",
        f"            hist[row, {m + 1}] = stretch",
        f"            hist[row, {m + 2}] = csw",
        *(f"            hist[row, {m + _AUX_COLS + i}] = u{i}" for i in range(nu)),
        "        if k == total:",
        "            break",
        *(f"        f{j} = y{j + n}" for j in range(n)),
        *(f"        a{j} = y{j} + f{j} * half" for j in range(m)),
        f"        {names('h_')}, = base(t + half, tab)",
        "        "
        + ", ".join(f"g{j}" for j in range(n, m))
        + f", _t, _s, _c = rhs({', '.join(f'a{j}' for j in range(m))}{us}, {names('h_')})",
        *(f"        g{j} = a{j + n}" for j in range(n)),
        *(f"        b{j} = y{j} + g{j} * half" for j in range(m)),
        "        "
        + ", ".join(f"p{j}" for j in range(n, m))
        + f", _t, _s, _c = rhs({', '.join(f'b{j}' for j in range(m))}{us}, {names('h_')})",
        *(f"        p{j} = b{j + n}" for j in range(n)),
        *(f"        c{j} = y{j} + p{j} * dt" for j in range(m)),
        f"        {names('s_')}, = base((k + 1) * dt, tab)",
        "        "
        + ", ".join(f"r{j}" for j in range(n, m))
        + f", _t, _s, _c = rhs({', '.join(f'c{j}' for j in range(m))}{us}, {names('s_')})",
        *(f"        r{j} = c{j + n}" for j in range(n)),
        *(
            f"        y{j} = y{j} + ((((f{j} + g{j} * 2.0) + p{j} * 2.0) + r{j}) * sixth)"
            for j in range(m)
        ),
        # Diverged (beyond integrators.DIVERGENCE_LIMIT) or not finite: stop, say when.
        "        if not ("
        + " and ".join(f"abs(y{j}) <= {codegen.literal(DIVERGENCE_LIMIT)}" for j in range(m))
        + "):",
        "            stats[15] = k + 1",
        "            break",
        *(f"    y_out[{j}] = y{j}" for j in range(m)),
        "    stats[0], stats[1], stats[2], stats[3] = t_sum, t_max, t_min, n_slack",
        "    stats[4], stats[5], stats[6], stats[7] = n_snap, prev, cos_min, seen",
        "    stats[8], stats[9], stats[10], stats[11] = w_v, w_a, w_p, w_lim",
        "    stats[12], stats[13] = w_lo, w_hi",
        "    stats[16], stats[17], stats[18] = t_ref, d_sum, d_sq",
        "    stats[19], stats[20], stats[21] = e0, e1, e2",
        "",
    ]
    return lines
