"""Optional numba kernels of the simulator's 100 Hz contact read and tactile sample.

numba is optional: without it, or with ``ASM_ENVS_DMP_NUMBA=0`` (the DMP core's switch,
:data:`asm_envs.constants.NUMBA_SWITCH_ENV`, read through :func:`asm_envs.dmp._accel.enabled`),
:class:`~asm_envs.sim.ScrapingSim` and :class:`~asm_envs.sim.tactile.BioTacArray` run their
numpy paths, which stay the reference.

The kernels do the numpy paths' floating-point operations in the numpy paths' order, so
they agree **bit for bit** (``tests/test_sim_accel.py`` checks it on random and on
simulated loads):

* :func:`contact_pass` is ``np.bincount(role, weights=efc_force[adr])``: a sequential sum
  per role, in contact order, from 0; the fingertip forces and torques from their
  sensors, with the numpy path's products and differences; the loaded edge spheres and
  their total force, summed in ``np.sum``'s pairwise order (:func:`_pairwise_sum`); and
  the warning-counter check.
* :func:`tactile_sample` is one call of ``BioTacArray.sample``: the pressure and shear
  contractions summed over pads (then force components) in index order from 0, as
  numpy's ``einsum`` does for these shapes; the torsion with ``np.cross``'s products; the
  film law; drift, low-pass, noise, ``rint`` and the 12-bit clip. The normal draws come
  from the episode's numpy generator (the caller fills ``z``), so the random stream is
  the same too.
* :func:`paint_scrape` is the Python loop of ``PaintGrid.scrape`` over the loaded edge
  points (integer cell bounds from the same float expressions).
* :func:`accumulate_loads` is, at the control steps between two tactile samples with
  ``tactile_average``, the numpy path's loads (the same sums as :func:`contact_pass`)
  added to the period's sums; :func:`average_loads` their mean at the sample, ``(sum +
  last) / k`` element by element, as the numpy path divides.
* :func:`control_targets` is ``ScrapingSim.step``'s Python arithmetic before ``mj_step``:
  the desired pose's quaternion renormalised, :func:`quat_to_zxy`, the z force and roll
  torque PI updates (:func:`pi_update`) and the actuator targets; and :func:`wrench` is
  ``ScrapingSim._update_wrench`` after it. ``quat_to_zxy`` and ``pi_update`` are one
  source each, which the Python path runs as Python (``simulator.quat_to_zxy``,
  ``controllers._PI.update``) and the kernels compiled. Python floats are IEEE doubles
  and ``math.asin``/``atan2``/``sqrt`` are the C library's in both, so these agree bit
  for bit too.

numba compiles no fused multiply-add unless ``fastmath`` allows it (it is off here), so
``a * b + c`` rounds twice, as in numpy.

One call of the pair costs a few microseconds against about 150 us for the numpy path
(whose cost is the dispatch of some forty small array operations, not arithmetic).
"""

from __future__ import annotations

import math

import numpy as np

from asm_envs.dmp._accel import _HAVE_NUMBA, enabled, numba

__all__ = ["accumulate_loads", "average_loads", "contact_pass", "control_targets", "enabled",
           "paint_scrape", "pi_update", "quat_to_zxy", "tactile_sample", "wrench"]


def _pairwise_sum_src(a, lo, n):  # pragma: no cover - also compiled
    """numpy's float64 pairwise summation of ``a[lo:lo + n]`` (``np.add.reduce``'s order).

    Blocks of at most 128 are summed with eight interleaved accumulators, shorter runs
    than eight sequentially, as ``pairwise_sum_DOUBLE`` in numpy's loops does; so
    ``np.sum`` of a contiguous float64 vector is reproduced bit for bit.
    """
    if n < 8:
        res = 0.0
        for i in range(lo, lo + n):
            res += a[i]
        return res
    if n <= 128:
        r0, r1, r2, r3 = a[lo], a[lo + 1], a[lo + 2], a[lo + 3]
        r4, r5, r6, r7 = a[lo + 4], a[lo + 5], a[lo + 6], a[lo + 7]
        i = 8
        while i < n - (n % 8):
            b = lo + i
            r0 += a[b]
            r1 += a[b + 1]
            r2 += a[b + 2]
            r3 += a[b + 3]
            r4 += a[b + 4]
            r5 += a[b + 5]
            r6 += a[b + 6]
            r7 += a[b + 7]
            i += 8
        res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
        while i < n:
            res += a[lo + i]
            i += 1
        return res
    n2 = n // 2
    n2 -= n2 % 8
    return _pairwise_sum(a, lo, n2) + _pairwise_sum(a, lo + n2, n - n2)


def _contact_pass(geom, efc_address, efc_force, role_lut, loads, n_pad_roles, threshold,
                  loaded, xmat, sensordata, finger_ids, force_adr, torque_adr,
                  finger_weight, shear, torque, warn_number, warn_index, warn0, qpos,
                  qacc):  # pragma: no cover - also compiled
    """The 100 Hz contact read in place; returns ``(n_loaded, normal_force, bad)``.

    * ``loads`` (n_roles,): normal force per role (pads, then edge spheres) from the
      contact list. ``geom`` (ncon, 2) and ``efc_address`` (ncon,) are MuJoCo's
      ``data.contact`` fields; with elliptic cones the first constraint row of a contact
      is its normal force.
    * ``shear[s] = R_s[2, :] * finger_weight - force sensor`` (the external force on
      fingertip ``s``: minus the hand's force on it, minus its weight, with
      ``finger_weight = m g``) and ``torque[s] = -torque sensor``.
    * ``loaded`` (n_edge,): edge spheres with a normal force above ``threshold``;
      ``n_loaded`` counts them and ``normal_force`` is their forces' sum in numpy's order.
    * ``bad``: a MuJoCo warning counter at ``warn_index`` moved off ``warn0``, or
      ``qpos[0]`` or ``qacc[0]`` is not finite.
    """
    _loads_into(geom, efc_address, efc_force, role_lut, loads, xmat, sensordata, finger_ids,
                force_adr, torque_adr, finger_weight, shear, torque)
    n_edge = loads.shape[0] - n_pad_roles
    n_loaded = 0
    for i in range(n_edge):
        on = loads[n_pad_roles + i] > threshold
        loaded[i] = on
        n_loaded += on
    normal_force = _pairwise_sum(loads, n_pad_roles, n_edge)
    bad = not (math.isfinite(qpos[0]) and math.isfinite(qacc[0]))
    for i in range(warn_index.shape[0]):
        if warn_number[warn_index[i]] != warn0[i]:
            bad = True
    return n_loaded, normal_force, bad


def _loads_into_src(geom, efc_address, efc_force, role_lut, loads, xmat, sensordata,
                    finger_ids, force_adr, torque_adr, finger_weight, shear,
                    torque):  # pragma: no cover - also compiled
    """The loads of a control step in place: the fingertips' shear and torque from their
    sensors, and the normal force per role (``np.bincount``'s sequential sums, in contact
    order, from 0); :func:`_contact_pass` and :func:`_accumulate_loads` start with it."""
    for s in range(finger_ids.shape[0]):
        b = finger_ids[s]
        fa = force_adr[s]
        ta = torque_adr[s]
        for i in range(3):
            shear[s, i] = xmat[b, 6 + i] * finger_weight - sensordata[fa + i]
            torque[s, i] = -sensordata[ta + i]
    loads[:] = 0.0
    for i in range(geom.shape[0]):
        r0 = role_lut[geom[i, 0]]
        r1 = role_lut[geom[i, 1]]
        role = r0 if r0 > r1 else r1
        if role >= 0:
            loads[role] += efc_force[efc_address[i]]


def _accumulate_loads(geom, efc_address, efc_force, role_lut, loads, xmat, sensordata,
                      finger_ids, force_adr, torque_adr, finger_weight, shear, torque,
                      pad_sum, shear_sum, torque_sum):  # pragma: no cover - also compiled
    """This control step's loads (:func:`_loads_into`) added to the tactile period's sums:
    ``pad_sum`` (n_fingers, n_pads) from the first ``n_fingers * n_pads`` roles,
    ``shear_sum`` and ``torque_sum`` (n_fingers, 3)."""
    _loads_into(geom, efc_address, efc_force, role_lut, loads, xmat, sensordata, finger_ids,
                force_adr, torque_adr, finger_weight, shear, torque)
    n_f, n_pads = pad_sum.shape
    for a in range(n_f):
        for p in range(n_pads):
            pad_sum[a, p] += loads[a * n_pads + p]
        for i in range(3):
            shear_sum[a, i] += shear[a, i]
            torque_sum[a, i] += torque[a, i]


def _average_loads(loads, shear, torque, pad_sum, shear_sum, torque_sum,
                   k):  # pragma: no cover - also compiled
    """The sample's loads become their period's mean, ``(sum + last) / k``; sums reset."""
    n_f, n_pads = pad_sum.shape
    for a in range(n_f):
        for p in range(n_pads):
            loads[a * n_pads + p] = (pad_sum[a, p] + loads[a * n_pads + p]) / k
            pad_sum[a, p] = 0.0
        for i in range(3):
            shear[a, i] = (shear_sum[a, i] + shear[a, i]) / k
            torque[a, i] = (torque_sum[a, i] + torque[a, i]) / k
            shear_sum[a, i] = 0.0
            torque_sum[a, i] = 0.0


def quat_to_zxy(qw: float, qx: float, qy: float, qz: float) -> tuple[float, float, float]:
    """(yaw, pitch, roll) [rad] with ``R = R_z(yaw) R_x(pitch) R_y(roll)`` from a quaternion.

    Plain Python (``asm_envs.sim.simulator.quat_to_zxy`` is this function) and compiled for
    :func:`_control_targets`.
    """
    r21 = 2.0 * (qy * qz + qw * qx)
    r20 = 2.0 * (qx * qz - qw * qy)
    r22 = 1.0 - 2.0 * (qx * qx + qy * qy)
    r01 = 2.0 * (qx * qy - qw * qz)
    r11 = 1.0 - 2.0 * (qx * qx + qz * qz)
    pitch = math.asin(max(-1.0, min(1.0, r21)))
    roll = math.atan2(-r20, r22)
    yaw = math.atan2(-r01, r11)
    return yaw, pitch, roll


def pi_update(par, st, measurement, on):  # pragma: no cover - also compiled
    """One discrete PI update with its measurement filter and clamping, in place.

    ``par`` is a controller's parameter row (kp, ki, target, limit, dt, alpha, sign) and
    ``st`` its state row (meas, integral, offset, active); returns the target offset (0
    when ``on`` is False, which also clears the loop). Plain Python for
    ``controllers._PI.update``, compiled for :func:`_control_targets`.
    """
    meas = st[0] + par[5] * (measurement - st[0])
    st[0] = meas
    if not on:
        # hand back smoothly: keeping the last offset while off would fight the plan, so
        # the loop restarts from zero integral each time it is switched on
        st[3] = 0.0
        st[1] = 0.0
        st[2] = 0.0
        return 0.0
    st[3] = 1.0
    err = par[2] - meas
    integral = st[1] + err * par[4]
    lim = par[3]
    out = par[6] * (par[0] * err + par[1] * integral)
    if -lim < out < lim:
        st[1] = integral  # integrate only while unsaturated (anti-windup)
    else:
        out = lim if out > 0 else -lim
    st[2] = out
    return out


def _control_targets(pose, home, z_ff, par, st, fz_world, roll_torque, force_on, roll_on,
                     ctrl):  # pragma: no cover - also compiled
    """The actuator targets ``ctrl[:6]`` of one control step; False for a bad pose.

    ``pose`` (7,) is the desired ``[x, y, z, qw, qx, qy, qz]``; ``par`` and ``st`` (2, 7)
    and (2, 4) the force and roll controllers' rows. Nothing is written for a bad pose
    (not finite, or a zero quaternion).
    """
    x, y, z = pose[0], pose[1], pose[2]
    qw, qx, qy, qz = pose[3], pose[4], pose[5], pose[6]
    n2 = qw * qw + qx * qx + qy * qy + qz * qz
    if not math.isfinite(x + y + z + n2) or n2 < 1e-12:
        return False
    if abs(n2 - 1.0) > 1e-12:
        inv = 1.0 / math.sqrt(n2)
        qw, qx, qy, qz = qw * inv, qx * inv, qy * inv, qz * inv
    yaw, pitch, roll = _quat_to_zxy(qw, qx, qy, qz)
    z += _pi_update(par[0], st[0], fz_world, force_on)
    roll += _pi_update(par[1], st[1], roll_torque, roll_on)
    ctrl[0] = x - home[0]
    ctrl[1] = y - home[1]
    ctrl[2] = z - home[2] + z_ff
    ctrl[3] = yaw
    ctrl[4] = pitch
    ctrl[5] = roll
    return True


def _wrench(ft, zrow, mg, com, out):  # pragma: no cover - also compiled
    """``ScrapingSim._update_wrench``: the external wrench at the TCP (hand frame) into
    ``out`` (6,) from the wrist sensor ``ft`` (6,), the hand's world-z row ``zrow`` and
    the payload's weight ``mg`` and centre of mass ``com``; returns its world z force."""
    fx, fy, fz, tx, ty, tz = ft[0], ft[1], ft[2], ft[3], ft[4], ft[5]
    r6, r7, r8 = zrow[0], zrow[1], zrow[2]
    gx, gy, gz = mg * r6, mg * r7, mg * r8
    cx, cy, cz = com[0], com[1], com[2]
    ex, ey, ez = -fx - gx, -fy - gy, -fz - gz
    out[0] = ex
    out[1] = ey
    out[2] = ez
    out[3] = -tx - (cy * gz - cz * gy)
    out[4] = -ty - (cz * gx - cx * gz)
    out[5] = -tz - (cx * gy - cy * gx)
    return r6 * ex + r7 * ey + r8 * ez


def _tactile_sample(pad_f, shear, torque, pressure_k, shear_k, torsion_k, centres, faces,
                    baseline, drift, filtered, z, primed, film, ratio, span, decay, step,
                    alpha, noise, max_count, out):  # pragma: no cover - also compiled
    """One tactile sample into ``out`` (int32, n_fingers * 19); updates drift and filter.

    Operation for operation ``BioTacArray.sample`` (see the module docstring); ``z`` is
    the (2, n_fingers, 19) standard-normal draw of the sample (drift, then noise).
    """
    n_f, n_pads, n_k = pressure_k.shape
    rest = 1.0 / (1.0 + ratio)
    for a in range(n_f):
        f0, f1, f2 = shear[a, 0], shear[a, 1], shear[a, 2]
        c0, c1, c2 = centres[a, 0], centres[a, 1], centres[a, 2]
        # torque about the contact centre: tau - c x f (np.cross's products), then . n_f
        x0 = torque[a, 0] - (c1 * f2 - c2 * f1)
        x1 = torque[a, 1] - (c2 * f0 - c0 * f2)
        x2 = torque[a, 2] - (c0 * f1 - c1 * f0)
        tors = 0.0 + x0 * faces[a, 0] + x1 * faces[a, 1] + x2 * faces[a, 2]
        for k in range(n_k):
            acc = 0.0
            for p in range(n_pads):
                acc += pad_f[a, p] * pressure_k[a, p, k]
            acc_s = 0.0
            for i in range(3):
                acc_s += shear[a, i] * shear_k[a, i, k]
            d = (acc + acc_s) + tors * torsion_k[a, k]
            x = 1.0 - d / film
            if x < 0.0:  # np.maximum(x, 0); a NaN passes through as there
                x = 0.0
            delta = span * (1.0 / (1.0 + ratio * x) - rest)
            dr = drift[a, k] * decay
            dr = dr + step * z[0, a, k]
            drift[a, k] = dr
            raw = (baseline[a, k] + delta) + dr
            if primed:
                fv = filtered[a, k] + alpha * (raw - filtered[a, k])
            else:
                fv = raw
            filtered[a, k] = fv
            v = np.rint(fv + noise * z[1, a, k])
            if v < 0.0:
                v = 0.0
            elif v > max_count:
                v = max_count
            out[a * n_k + k] = np.int32(v)


def _paint_scrape(mask, pts, prev, loaded, half_width, x0, y0, inv):  # pragma: no cover
    """``PaintGrid.scrape``'s loop: clear the swept cells; returns the cells removed.

    The same float operations as the Python loop (``math.ceil``/``floor`` of the same
    expressions). Returns -1, touching nothing, if a loaded point is not finite, so the
    caller can take the Python path (which raises there).
    """
    n_along, n_across = mask.shape
    for i in range(pts.shape[0]):
        if loaded[i] and not (math.isfinite(pts[i, 0]) and math.isfinite(pts[i, 1])
                              and math.isfinite(prev[i, 1])):
            return -1
    removed = 0
    for i in range(pts.shape[0]):
        if not loaded[i]:
            continue
        px, py, qy = pts[i, 0], pts[i, 1], prev[i, 1]
        b0 = max(0, math.ceil((px - half_width - x0) * inv - 0.5))
        b1 = min(n_across - 1, math.floor((px + half_width - x0) * inv - 0.5))
        a0 = max(0, math.floor((min(py, qy) - y0) * inv))
        a1 = min(n_along - 1, math.floor((max(py, qy) - y0) * inv))
        for a in range(a0, a1 + 1):
            for b in range(b0, b1 + 1):
                if mask[a, b]:
                    mask[a, b] = False
                    removed += 1
    return removed


def _jit(fn):
    """``fn`` compiled by numba when it is importable, else ``fn`` itself."""
    if _HAVE_NUMBA:
        return numba.njit(cache=True, nogil=True)(fn)
    return fn  # pragma: no cover - depends on the environment


# the recursion in _pairwise_sum_src and the call in _contact_pass resolve this global
_pairwise_sum = _jit(_pairwise_sum_src)
contact_pass = _jit(_contact_pass)
tactile_sample = _jit(_tactile_sample)
paint_scrape = _jit(_paint_scrape)
_loads_into = _jit(_loads_into_src)
accumulate_loads = _jit(_accumulate_loads)
average_loads = _jit(_average_loads)
_pi_update = _jit(pi_update)
_quat_to_zxy = _jit(quat_to_zxy)
control_targets = _jit(_control_targets)
wrench = _jit(_wrench)
