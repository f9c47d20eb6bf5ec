"""The compiled motion-drive loop (numba).  Scalar code, one time step per iteration.

The algorithm is documented in docs/drive.md (the step numbers below are that page's) and in
:mod:`motioncore.drive.reference`, its plain-Python twin, against which this kernel is tested to
1e-9.  Everything is SI.  The configuration is one record (:data:`~motioncore.drive.config.CFG_DTYPE`).

The kernel is four modules: :mod:`._prims` (scalar building blocks and the limiter), :mod:`._legs`
(hexapod legs), :mod:`._step` (one step, the named tuples, the base model) and this one (the loops:
:func:`run`, :func:`run_batch`, :func:`stream_step`).  Numba inlines the step into each loop; each
module is compiled and cached (``cache=True``) with the functions it uses.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import njit, prange

from ..units import G0
from ._legs import _CHUNK, _buffer_legs, _leg_constants, _legs_chunk
from ._prims import _FAST, limit_axis, soft_saturate  # noqa: F401  (re-exported: the tests use them)
from ._step import Coef, Out, State, _base_step, _coef, _initial_state, _step  # noqa: F401
from .config import (
    FLAG_POSITION,
    N_SUMS,
    SUM_FINAL,
    SUM_LEG_ACC,
    SUM_LEG_STROKE,
    SUM_LEG_TAIL_STROKE,
    SUM_LEG_VEL,
    SUM_MAX,
    SUM_PLIM,
    SUM_SQ,
    SUM_TAIL_MAX,
    SUM_TAIL_PLIM,
)

CUT_SIZE = 19
"""Length of a cut-off record (:func:`run_cut`): [E_MC bound, 6 E_MC coefficients, 6 travel caps,
6 squared-error caps]."""
_CUT_EVERY = 64
"""The cut-off is tested every this many steps (and at the first)."""


@njit(cache=True)
def run(u: Any, gains: Any, washouts: Any, cfg: Any, store: bool,
        prod: Any, pos: Any, vel: Any, acc: Any, tilt: Any, flags: Any, sums: Any,
        llen: Any, lrate: Any, lacc: Any) -> None:
    """:func:`run_cut` without a cut-off: the whole run and tail, always."""
    run_cut(u, gains, washouts, cfg, store, prod, pos, vel, acc, tilt, flags, sums, llen, lrate, lacc,
            np.empty(CUT_SIZE), False)


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def run_cut(u: Any, gains: Any, washouts: Any, cfg: Any, store: bool,
            prod: Any, pos: Any, vel: Any, acc: Any, tilt: Any, flags: Any, sums: Any,
            llen: Any, lrate: Any, lacc: Any, cut: Any, cut_on: bool) -> int:
    """Drive the trajectory ``u`` (N, 6), then ``cfg.n_tail`` rest steps, with one parameter set.

    ``cfg`` is a (1,) record array of :data:`~motioncore.drive.config.CFG_DTYPE`.  When ``store``
    is true the (N + n_tail, 6) histories and ``tilt`` (2, N + n_tail) (pitch tilt, roll tilt) are filled; ``sums`` (N_SUMS,) is always
    filled (layout: the ``SUM_*`` offsets of :mod:`~motioncore.drive.config`).  During the tail the
    desired accelerations are rest: 0, heave -g, no rotation.

    For a hexapod (``cfg.hexapod``) every step also computes the six legs' length, rate and
    acceleration from the pose, its rates and accelerations (domain reference 9.2) into the leg sums,
    and, when ``store``, into ``llen``, ``lrate``, ``lacc`` (N + n_tail, 6).

    Each step is :func:`_step` (the stream's too); its state is a named tuple of scalars, which
    live in registers.

    The cut-off (``cut_on``; the optimiser's, docs/optimizer.md 'Cut-off'): ``cut`` (CUT_SIZE,) =
    [b, c_0..c_5, xcap_0..xcap_5, qcap_0..qcap_5].  At the first step and every ``_CUT_EVERY`` steps
    the run stops early, returning the number of steps run, as soon as sum_i c_i sq_i > b (the E_MC
    so far above the bound; the squared errors only grow), or the max |position| of an axis so far
    (run or tail) exceeds xcap_i, or an axis' squared error so far exceeds qcap_i.  Every such test
    only grows, so a stopped run's final values would pass it too.  The sums are then partial.
    Returns 0 when the run went to the end.
    """
    n = u.shape[0]
    c = cfg[0]
    n_tail = c.n_tail
    p = _coef(c, gains, washouts)

    for j in range(N_SUMS):
        sums[j] = 0.0
    legs_on = c.hexapod == 1
    lconst = _leg_constants(c)
    m_run, m_tail, m_vel, m_acc = np.zeros(6), np.zeros(6), np.zeros(6), np.zeros(6)
    nb = _CHUNK if legs_on else 1
    buf = np.empty((24, nb))
    tmp = np.empty((3, nb))
    cnt = 0
    p0x, p0y, p0z = c.leg_p0[0], c.leg_p0[1], c.leg_p0[2]

    st = _initial_state(p, c.x_init, u[0, 0] if n > 0 else 0.0, u[0, 1] if n > 0 else 0.0)
    base_on = c.base_on == 1
    bw = np.empty(30 + 18 * (c.base_delay + 1) if base_on else 1)

    last = n + n_tail - 1
    for k in range(n + n_tail):
        if k < n:
            u0, u1, u2, u3, u4, u5 = u[k, 0], u[k, 1], u[k, 2], u[k, 3], u[k, 4], u[k, 5]
        else:  # settling tail: the desired accelerations step to rest
            u0, u1, u2, u3, u4, u5 = 0.0, 0.0, -G0, 0.0, 0.0, 0.0
        st, o = _step(st, p, legs_on, u0, u1, u2, u3, u4, u5)
        if base_on:
            o = _base_step(o, c, p, legs_on, bw, k)
        x0, x1, x2, e0, e1, e2 = o.x0, o.x1, o.x2, o.e0, o.e1, o.e2
        f0, f1, f2, f3, f4, f5 = o.f0, o.f1, o.f2, o.f3, o.f4, o.f5

        # hexapod legs: buffered, computed per chunk of steps, vectorised over time
        if legs_on:
            _buffer_legs(buf, cnt, o, p0x, p0y, p0z)
            cnt += 1
            if cnt == _CHUNK or k == n - 1 or k == last:
                _legs_chunk(buf, cnt, lconst, m_run if k < n else m_tail, m_vel, m_acc, tmp, store,
                            llen, lrate, lacc, k + 1 - cnt)
                cnt = 0

        if store:
            prod[k, 0] = o.fx
            prod[k, 1] = o.fy
            prod[k, 2] = o.fz
            prod[k, 3] = o.ax_
            prod[k, 4] = o.ay_
            prod[k, 5] = o.az_
            pos[k, 0] = x0
            pos[k, 1] = x1
            pos[k, 2] = x2
            pos[k, 3] = e0
            pos[k, 4] = e1
            pos[k, 5] = e2
            vel[k, 0] = o.v0
            vel[k, 1] = o.v1
            vel[k, 2] = o.v2
            vel[k, 3] = o.ed0
            vel[k, 4] = o.ed1
            vel[k, 5] = o.ed2
            acc[k, 0] = o.a0
            acc[k, 1] = o.a1
            acc[k, 2] = o.a2
            acc[k, 3] = o.edd0
            acc[k, 4] = o.edd1
            acc[k, 5] = o.edd2
            tilt[0, k] = o.th_t
            tilt[1, k] = o.ph_t
            flags[k, 0] = f0
            flags[k, 1] = f1
            flags[k, 2] = f2
            flags[k, 3] = f3
            flags[k, 4] = f4
            flags[k, 5] = f5
        if k < n:
            d = o.fx - u0
            sums[SUM_SQ] += d * d
            d = o.fy - u1
            sums[SUM_SQ + 1] += d * d
            d = o.fz - u2
            sums[SUM_SQ + 2] += d * d
            d = o.ax_ - u3
            sums[SUM_SQ + 3] += d * d
            d = o.ay_ - u4
            sums[SUM_SQ + 4] += d * d
            d = o.az_ - u5
            sums[SUM_SQ + 5] += d * d
            m = SUM_MAX
            pp = SUM_PLIM
        else:
            m = SUM_TAIL_MAX
            pp = SUM_TAIL_PLIM
        sums[m] = max(sums[m], abs(x0))
        sums[m + 1] = max(sums[m + 1], abs(x1))
        sums[m + 2] = max(sums[m + 2], abs(x2))
        sums[m + 3] = max(sums[m + 3], abs(e0))
        sums[m + 4] = max(sums[m + 4], abs(e1))
        sums[m + 5] = max(sums[m + 5], abs(e2))
        if k == last:  # the pose at the last sample (end of the tail, or of the run without one)
            sums[SUM_FINAL] = abs(x0)
            sums[SUM_FINAL + 1] = abs(x1)
            sums[SUM_FINAL + 2] = abs(x2)
            sums[SUM_FINAL + 3] = abs(e0)
            sums[SUM_FINAL + 4] = abs(e1)
            sums[SUM_FINAL + 5] = abs(e2)
        if (f0 | f1 | f2 | f3 | f4 | f5) & FLAG_POSITION:
            sums[pp] += 1.0 if f0 & FLAG_POSITION else 0.0
            sums[pp + 1] += 1.0 if f1 & FLAG_POSITION else 0.0
            sums[pp + 2] += 1.0 if f2 & FLAG_POSITION else 0.0
            sums[pp + 3] += 1.0 if f3 & FLAG_POSITION else 0.0
            sums[pp + 4] += 1.0 if f4 & FLAG_POSITION else 0.0
            sums[pp + 5] += 1.0 if f5 & FLAG_POSITION else 0.0
        if cut_on and k % _CUT_EVERY == 0 and k < last:
            fp = 0.0
            stop = False
            for i in range(6):
                fp += cut[1 + i] * sums[SUM_SQ + i]
                if (sums[SUM_MAX + i] > cut[7 + i] or sums[SUM_TAIL_MAX + i] > cut[7 + i]
                        or sums[SUM_SQ + i] > cut[13 + i]):
                    stop = True
            if stop or fp > cut[0]:
                return k + 1

    if legs_on:
        for i in range(6):
            sums[SUM_LEG_STROKE + i] = m_run[i]
            sums[SUM_LEG_TAIL_STROKE + i] = m_tail[i]
            sums[SUM_LEG_VEL + i] = m_vel[i]
            sums[SUM_LEG_ACC + i] = m_acc[i]
    return 0


@njit(cache=True, parallel=True)
def run_batch(u: Any, params: Any, cfgs: Any, out: Any) -> None:
    """Sums for M parameter sets at once: params (M, 12), cfgs (M,) records, out (M, N_SUMS).

    No histories are stored (the 1-row dummies stand in for them and are never written); ``out``
    is the caller's buffer.  See :func:`run` for the meaning of the sums.
    """
    m = params.shape[0]
    dummy6 = np.empty((1, 6))
    dummy2 = np.empty((2, 1))
    dflags = np.empty((1, 6), dtype=np.uint8)
    for p in prange(m):
        run(u, params[p, :6], params[p, 6:], cfgs[p:p + 1], False, dummy6, dummy6, dummy6, dummy6, dummy2, dflags,
            out[p], dummy6, dummy6, dummy6)


@njit(cache=True, parallel=True)
def run_batch_cut(u: Any, params: Any, cfgs: Any, cuts: Any, out: Any, stopped: Any) -> None:
    """:func:`run_batch` with a cut-off record per parameter set (``cuts`` (M, CUT_SIZE), see
    :func:`run_cut`; a row whose bound is +inf and caps +inf never stops): ``stopped`` (M,) int64
    receives each run's return (0 = ran to the end, else the steps run before it stopped)."""
    m = params.shape[0]
    dummy6 = np.empty((1, 6))
    dummy2 = np.empty((1, 2))
    dflags = np.empty((1, 6), dtype=np.uint8)
    for p in prange(m):
        stopped[p] = run_cut(u, params[p, :6], params[p, 6:], cfgs[p:p + 1], False, dummy6, dummy6, dummy6,
                             dummy6, dummy2, dflags, out[p], dummy6, dummy6, dummy6, cuts[p], True)


# ------------------------------------------------------------------ the stream: one step per call
@njit(cache=True, inline="always")
def _load_state(r: Any) -> Any:
    """The :data:`State` held in the record ``r`` (``STATE_DTYPE``)."""
    return State(r.x[0], r.x[1], r.x[2], r.v[0], r.v[1], r.v[2], r.beta[0], r.beta[1], r.beta[2],
                 r.beta_rate[0], r.beta_rate[1], r.beta_rate[2], r.a_prev[0], r.a_prev[1], r.a_prev[2],
                 r.a_prev[3], r.a_prev[4], r.a_prev[5], r.tilt_lp[0], r.tilt_lp_rate[0], r.tilt_lp[1],
                 r.tilt_lp_rate[1], r.tilt[0], r.tilt_rate[0], r.tilt[1], r.tilt_rate[1])


@njit(cache=True, inline="always")
def _store_state(r: Any, st: Any) -> None:
    r.x[0], r.x[1], r.x[2] = st.x0, st.x1, st.x2
    r.v[0], r.v[1], r.v[2] = st.v0, st.v1, st.v2
    r.beta[0], r.beta[1], r.beta[2] = st.b0, st.b1, st.b2
    r.beta_rate[0], r.beta_rate[1], r.beta_rate[2] = st.bd0, st.bd1, st.bd2
    r.a_prev[0], r.a_prev[1], r.a_prev[2] = st.ap0, st.ap1, st.ap2
    r.a_prev[3], r.a_prev[4], r.a_prev[5] = st.ap3, st.ap4, st.ap5
    r.tilt_lp[0], r.tilt_lp_rate[0], r.tilt_lp[1], r.tilt_lp_rate[1] = st.lx, st.lxd, st.ly, st.lyd
    r.tilt[0], r.tilt_rate[0], r.tilt[1], r.tilt_rate[1] = st.th_t, st.q_th, st.ph_t, st.q_ph


@njit(cache=True, inline="always")
def _all_finite(x: Any) -> bool:
    """True if the six float64 values are finite.  On their bits (exponent all ones = inf or NaN):
    a float test would be folded away under the kernel's fastmath ``nnan``/``ninf``."""
    b = x.view(np.int64)
    for i in range(6):
        if (b[i] >> 52) & 0x7FF == 0x7FF:
            return False
    return True


@njit(cache=True, inline="always")
def _blend(a: Any, b: Any, w: float, out: Any) -> None:
    for i in range(a.shape[0]):
        out[i] = (1.0 - w) * a[i] + w * b[i]


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def stream_step(cfg: Any, vec: Any, state: Any, sample: Any, out: Any, work: Any) -> int:
    """One step of the stream: ``state`` (1,) ``STATE_DTYPE`` advanced in place on ``sample`` (6,), the
    step's outputs into ``out`` (1,) ``OUT_DTYPE``.  ``work`` (WORK_SIZE,) is scratch for the legs.

    ``cfg`` (3,) ``CFG_DTYPE`` and ``vec`` (3, 12) parameter vectors (G, Omega) are, in this order, the
    ones in effect, the ones a parameter switch started from, and its target.  While a switch is in
    progress (``state.blend_left`` > 0 of ``state.blend_steps``) the parameter vector and the tilt
    channels' settings in effect move linearly from the start to the target, one step at a time.

    The step is :func:`_step`, as in :func:`run`; the first step (``state.k == 0``) starts from
    :func:`_initial_state` on its own sample, as :func:`run` does on the trajectory's first sample.
    Returns 0, or 1 without touching anything if the sample is not finite.
    """
    if not _all_finite(sample):
        return 1
    r = state[0]
    o = out[0]
    if r.blend_left > 0:
        r.blend_left -= 1
        w = 1.0 - r.blend_left / r.blend_steps
        _blend(vec[1], vec[2], w, vec[0])
        ce, ca, cb = cfg[0], cfg[1], cfg[2]
        _blend(ca.tilt_omega, cb.tilt_omega, w, ce.tilt_omega)
        _blend(ca.tilt_zeta, cb.tilt_zeta, w, ce.tilt_zeta)
        _blend(ca.tilt_rate, cb.tilt_rate, w, ce.tilt_rate)
        _blend(ca.tilt_accel, cb.tilt_accel, w, ce.tilt_accel)
        _blend(ca.tilt_max, cb.tilt_max, w, ce.tilt_max)
        _blend(ca.tilt_knee, cb.tilt_knee, w, ce.tilt_knee)
    c = cfg[0]
    p = _coef(c, vec[0, :6], vec[0, 6:])
    u0, u1, u2, u3, u4, u5 = sample[0], sample[1], sample[2], sample[3], sample[4], sample[5]
    k = r.k
    if k == 0:
        st = _initial_state(p, c.x_init, u0, u1)
    else:
        st = _load_state(r)
    legs_on = c.hexapod == 1
    st, s = _step(st, p, legs_on, u0, u1, u2, u3, u4, u5)
    if c.base_on == 1:
        s = _base_step(s, c, p, legs_on, work[63:], k)
    _store_state(r, st)
    r.k = k + 1
    o.k = k
    o.time = k * c.dt
    o.position[0], o.position[1], o.position[2] = s.x0, s.x1, s.x2
    o.position[3], o.position[4], o.position[5] = s.e0, s.e1, s.e2
    o.velocity[0], o.velocity[1], o.velocity[2] = s.v0, s.v1, s.v2
    o.velocity[3], o.velocity[4], o.velocity[5] = s.ed0, s.ed1, s.ed2
    o.acceleration[0], o.acceleration[1], o.acceleration[2] = s.a0, s.a1, s.a2
    o.acceleration[3], o.acceleration[4], o.acceleration[5] = s.edd0, s.edd1, s.edd2
    o.produced[0], o.produced[1], o.produced[2] = s.fx, s.fy, s.fz
    o.produced[3], o.produced[4], o.produced[5] = s.ax_, s.ay_, s.az_
    for i in range(6):
        o.desired[i] = sample[i]
    o.tilt[0], o.tilt[1] = s.th_t, s.ph_t
    o.flags[0], o.flags[1], o.flags[2] = s.f0, s.f1, s.f2
    o.flags[3], o.flags[4], o.flags[5] = s.f3, s.f4, s.f5
    if legs_on:
        buf = work[0:24].reshape((24, 1))
        tmp = work[24:27].reshape((3, 1))
        m = work[27:45].reshape((3, 6))
        lg = work[45:63].reshape((3, 1, 6))
        for i in range(18):
            work[27 + i] = 0.0
        _buffer_legs(buf, 0, s, c.leg_p0[0], c.leg_p0[1], c.leg_p0[2])
        _legs_chunk(buf, 1, _leg_constants(c), m[0], m[1], m[2], tmp, True, lg[0], lg[1], lg[2], 0)
        for i in range(6):
            o.legs[i] = lg[0, 0, i]
            o.leg_rate[i] = lg[1, 0, i]
            o.leg_acceleration[i] = lg[2, 0, i]
    return 0
