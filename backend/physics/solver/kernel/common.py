"""What the compiled kernels of the time loop share: the fast-math flags, borrowed array
references, the column layouts of their per-evaluation work arrays (frame cache, contact
point buffer, creep damping block), and the small dense solve of the creep treatments."""

from __future__ import annotations

from typing import Literal

from numba import config as _numba_config
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic

# floating-point contraction/reassociation allowed; NaN/Inf semantics kept (divergence checks rely on them)
FASTMATH = {"contract", "reassoc", "nsz", "arcp"}

# The sections of the right-hand side (one per concept) are inlined into it at numba IR level.
# Numba passes every array argument as its flattened fields (data, shape, strides, ...), so a call
# per section and wheelset with some twenty arrays costs ~25 % of the step (measured, 1 car:
# 4.0 µs per evaluation called, 3.1 µs inlined, the same as one monolithic function). Inlining
# costs ~8 s of first compile. Set to "never" to profile the sections one by one.
SECTION_INLINE: Literal["never", "always"] = "always"


# numba.core.config creates its options at import time through globals(): not visible to mypy
if _numba_config.DISABLE_JIT:  # type: ignore[attr-defined]

    def borrowed(array):
        """Interpreted mode: the array itself."""
        return array

else:

    @intrinsic
    def borrowed(typingctx, array):
        """A reference to ``array`` without its reference-counted owner (compiled).

        Numba counts the references of every array argument of a compiled call (an atomic
        increment and decrement each); with some thirty arrays per right-hand side that is
        ≈ 0.3 µs per step. The time loop owns its arrays for the whole run, so it hands
        :func:`rhs` these borrowed references (NULL meminfo: the counting is a no-op). Use
        only while the original array is alive, and never return one to Python.
        """
        if not isinstance(array, types.Array):
            return None

        def codegen(context, builder, signature, args):
            src = context.make_array(array)(context, builder, value=args[0])
            dst = context.make_array(array)(context, builder)
            dst.meminfo = cgutils.get_null_value(dst.meminfo.type)
            dst.parent = cgutils.get_null_value(dst.parent.type)
            dst.nitems = src.nitems
            dst.itemsize = src.itemsize
            dst.data = src.data
            dst.shape = src.shape
            dst.strides = src.strides
            return dst._getvalue()

        return array(array), codegen


# frame cache columns (per body, per evaluation)
F_S = 0
F_X = 1
F_Y = 2
F_CURV = 3
F_DCURV = 4
F_CANT = 5
F_DCANT = 6
F_R = 7  # 9 entries, row-major R = Rz(h) Rx(c)
F_DR = 16  # 9 entries, dR/ds
F_GAUGE = 25
F_YL = 26
F_ZL = 27
F_YR = 28
F_ZR = 29
F_DYL = 30  # d/ds of the irregularities
F_DZL = 31
F_DYR = 32
F_DZR = 33
F_COSH = 34
F_SINH = 35
F_H = 36
NFRAME = 37

# per-contact-point buffer columns (pass A -> pass B); the buffer is (wheelset, point, column)
CB_SIDE = 0
CB_K = 1
CB_N = 2
CB_DELTA = 3
CB_T0Z = 4
CB_N0Y = 5
CB_N0Z = 6
CB_RR = 7
CB_YC = 8
CB_F11 = 9
CB_F22 = 10
CB_F23 = 11
CB_F33 = 12
CB_CX = 13
CB_CY = 14
CB_SPIN = 15
CB_MU = 16
CB_A = 17
CB_B = 18
CB_LW = 19
CB_LR = 20
CB_PN = 21
CB_LEAD = 22  # longitudinal position of the point relative to the wheelset centre, track axes [m]
CB_NPT = 23  # row 0 only: the number of points of the wheelset
CB_SHARE = 24  # the point's share of its Hertz force where its patch overlaps another's (pass A)
CB_KN = 25  # the point's normal contact stiffness dN/dδn (tangent, after the share) [N/m]
CB_PSI = 26  # the wheelset's yaw relative to the track at the point's evaluation [rad]
NCB = 27

# creep damping block per wheelset (implicit treatment, :func:`creep_filter`): local DOF order
# wheelset x, y, z, roll, yaw, left rail y, z, right rail y, z
NCD = 9
CD_ROWS = 7  # work rows: gx, gy, gs, hx, hy, hs, quasi-static-spin projection
#: κ of the implicit creep treatment on the flexible rails' coordinates (track.flexible_creep_filter).
#: The rail head's effective mass (≈ 5 kg laterally) under creep damping f/v ≈ 1e7 N s/m relaxes
#: 100–1000 times faster than the step, and the filtered rate λΔt / (1 + κλΔt) tends to 1/κ. Zhai's
#: velocity update is the two-step Adams–Bashforth rule, whose roots on ẋ = −λ'x at λ'Δt = 1 are
#: 0.5 and −1: with κ = 1 that limit is an undamped period-2 oscillation. With κ = 2 they are 0.64
#: and −0.39 (z² − z/4 − 1/4 = 0). The wheelset's own coordinates keep the engine's κ.
RAIL_CREEP_KAPPA = 2.0
#: β of the flexible track's implicit treatment of the normal contact stiffness
#: (track.flexible_creep_filter): the step solves (M + Δt C_m + Jᵀ (Δt K C + β Δt² S) J) a' = M a,
#: S the contacts' tangent normal stiffness, the stiffness term of Newmark's effective mass
#: (Newmark 1959, J. Eng. Mech. Div. ASCE 85:67–94) taken on the stiff partition only, as in the
#: implicit–explicit partitions of Hughes & Liu (1978, J. Appl. Mech. 45:371–374). A contact mode of
#: frequency ω then steps at ω_eff² = ω² / (1 + β ω² Δt²), so ω_eff Δt < 1/√β at any stiffness:
#: inside Zhai's ω Δt < 2 for β > ¼. Its price is an inertia β (ω Δt)² m added to the relative
#: normal motion of wheel and rail head (m the head's ≈ 5 kg): at 2.4e-4 s and 1 GN/m, 17 kg for
#: β = 0.3, 58 kg for β = 1 (twice that at 2 GN/m). Measured on the 1-car yard at 25 km/h against the explicit step
#: (max Q/P 0.631): β = 0.3 gives 0.633, β = 1 gives 1.32 (a flange impact at 43.8 m on a head
#: made 12 times heavier). So β is the smallest with a margin above ¼:
#: ω_eff Δt < 1.83, which holds while the stiffness rises by less than 20 % within one step.
RAIL_CONTACT_BETA = 0.3


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def solve_in_place(mat, rhs, n):
    """Gaussian elimination with partial pivoting on the leading n × n block of ``mat`` for the
    right-hand-side columns of ``rhs`` (≥ n rows); the solution replaces ``rhs``. (The sizes are
    read from the arrays, not passed as constants: numba compiles a function once per literal
    argument value.)"""
    ncol = rhs.shape[1]
    for k in range(n):
        p = k
        best = abs(mat[k, k])
        for i in range(k + 1, n):
            if abs(mat[i, k]) > best:
                best = abs(mat[i, k])
                p = i
        if p != k:
            for j in range(k, n):
                tmp = mat[k, j]
                mat[k, j] = mat[p, j]
                mat[p, j] = tmp
            for j in range(ncol):
                tmp = rhs[k, j]
                rhs[k, j] = rhs[p, j]
                rhs[p, j] = tmp
        piv = mat[k, k]
        for i in range(k + 1, n):
            f = mat[i, k] / piv
            if f != 0.0:
                for j in range(k + 1, n):
                    mat[i, j] -= f * mat[k, j]
                for j in range(ncol):
                    rhs[i, j] -= f * rhs[k, j]
    for i in range(n - 1, -1, -1):
        for j in range(ncol):
            acc = rhs[i, j]
            for m in range(i + 1, n):
                acc -= mat[i, m] * rhs[m, j]
            rhs[i, j] = acc / mat[i, i]
