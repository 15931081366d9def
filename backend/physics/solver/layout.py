"""Column layout of the flat float64 arrays handed to the compiled dynamics kernel.

The assembly (plain Python, :mod:`backend.physics.vehicle.consist`) fills these arrays;
the kernel (:mod:`backend.physics.solver.kernel`) reads them by these indices. All
values SI; integers (body / wheelset / table indices) are stored as floats and read
with ``int()`` after a finiteness guard.

State vector ``q`` (and ``qd``): 6 DOF per rigid body ``(x, y, z, roll, pitch, yaw)``
in the body's own track-following frame (x forward, y right, z down), bodies first,
then 2 DOF per wheel for the lumped co-moving rail mass under it ``(y_rail, z_rail)``.
"""

from __future__ import annotations

# --- bodies (nb, NBODY) ---------------------------------------------------------------
B_MASS = 0
B_IX = 1
B_IY = 2
B_IZ = 3
B_OFFSET = 4  # chainage offset of the body's frame from the reference chainage [m]
B_Z0 = 5  # nominal CoG height in the track frame, z down (negative above the rail) [m]
B_SPIN_RADIUS = 6  # nominal rolling radius r0 for a wheelset (spin Ω = v / r0), else 0
B_CAR = 7
B_KIND = 8  # 0 car body, 1 bogie frame, 2 wheelset, 3 other
NBODY = 9

# --- connections: linear spring-dampers between two attachment points (nc, NCONN) ----
C_A = 0  # body index of end a (-1: the track-following frame of body b)
C_B = 1  # body index of end b
C_PA = 2  # 3 columns: attachment on a relative to a's CoG, frame a [m]
C_PB = 5  # 3 columns: attachment on b relative to b's CoG, frame b [m]
C_K = 8  # 3 columns: translational stiffness x, y, z [N/m]
C_C = 11  # 3 columns: translational damping x, y, z [N s/m]
C_KR = 14  # 3 columns: rotational stiffness roll, pitch, yaw [N m/rad]
C_CR = 17  # 3 columns: rotational damping [N m s/rad]
C_F0 = 20  # 3 columns: preload force on b at zero deflection, frame a [N]
C_KIND = 23  # 0 primary, 1 secondary, 2 anti-roll, 3 restraint to the track frame
NCONN = 24

# --- wheelsets (nws, NWS) -------------------------------------------------------------
W_BODY = 0
W_R0 = 1  # nominal rolling radius [m]
W_E = 2  # half distance of the nominal contact points a0 [m] (conical model)
W_BB = 3  # half flange-back distance [m] (table model: contact y = ±(W_BB + lateral_wheel))
W_TAB_L = 4  # contact table index of the left wheel (table model)
W_TAB_R = 5
W_MU_L = 6  # tread friction coefficient on the left rail
W_MU_R = 7
W_LIM = 8  # LIM index hung from this axle (-1: none)
W_CAR = 9
W_MUF_L = 10  # flange friction coefficient on the left rail (blended in by contact angle)
W_MUF_R = 11
NWS = 12

# --- lumped co-moving rail mass per wheel (2 nws, NRAIL); wheel index = 2 w + side ---
R_MASS = 0
R_KY = 1
R_CY = 2
R_KZ = 3
R_CZ = 4
R_F0Z = 5  # preload on the rail mass (upward, i.e. negative, = static wheel load) [N]
R_RIGID = 6  # 1: rail held fixed (irregularity only)
NRAIL = 7

# --- contact parameters (vector) ------------------------------------------------------
CP_MODEL = 0  # 0 conical (analytic), 1 tables
CP_CONICITY = 1  # λ (conical)
CP_CONTACT_ANGLE = 2  # δ0 [rad] (conical)
CP_HERTZ_G = 3  # G [m/N^(2/3)]: N = (δn/G)^(3/2) (conical, normal law 0)
CP_F11 = 4  # conical creep coefficients [N], [N], [N m], [N m²]
CP_F22 = 5
CP_F23 = 6
CP_F33 = 7
CP_CREEP = 8  # 0 off, 1 linear Kalker, 2 Kalker + Shen-Hedrick-Elkins
CP_NORMAL = 9  # 0 Hertz, 1 linear spring (conical only)
CP_K_LINEAR = 10  # [N/m]
CP_SHEAR_MODULUS = 11  # G [Pa]
CP_POISSON = 12
CP_Y_LIMIT = 13  # [m] conical: |y_rel| off the rail; tables: shift towards the wheel's own flange (climbed)
CP_K_POINTS = 14  # contact points per wheel
CP_SEMI_A = 15  # conical: semi-axis a coefficient a = c_a N^(1/3) [m/N^(1/3)]
CP_SEMI_B = 16
CP_SPIN_QS = 17  # 1: wheelset spin perturbation quasi-static (Σ r Fx = 0), pitch DOF frozen
CP_RAIL_VELOCITY = 18  # 1: rail mass velocities enter the creepages (stiff f/v damping on the rail DOFs)
CP_SHARE_OVERLAPS = 19  # 1: points of one wheel whose Hertz patches overlap share their force
NCP = 20

# --- contact table fields (ntab, ny, K, NTF) ------------------------------------------
# only what the time loop reads: the principal curvatures enter through T_HERTZ_C and the
# semi-axis coefficients, computed once when the table is built
T_VALID = 0
T_GAP = 1
T_RADIUS = 2
T_ANGLE = 3
T_LAT_WHEEL = 4
T_LAT_RAIL = 5
T_HERTZ_C = 6  # δ = C N^(2/3) [m/N^(2/3)]
T_SEMI_A = 7  # a = c_a N^(1/3)
T_SEMI_B = 8
T_C11 = 9
T_C22 = 10
T_C23 = 11
T_C33 = 12
T_COS_ANGLE = 13
T_SIN_ANGLE = 14
T_LEAD = 15  # longitudinal position of the point ahead of the axle's vertical plane [m] (the flange lead)
NTF = 16

# --- contact table header (ntab, NTH): uniform grids over y and yaw ψ -------------------
TH_Y0 = 0
TH_DY = 1
TH_NY = 2
TH_K = 3
TH_NF = 4
TH_YAW0 = 5
TH_DYAW = 6
TH_NYAW = 7
NTH = 8

# --- line samples on a uniform chainage grid (ng, NLINE) ------------------------------
L_X = 0
L_Y = 1
L_HEADING = 2
L_CURV = 3
L_DCURV = 4
L_CANT = 5
L_DCANT = 6
L_GAUGE_HALF = 7  # half gauge widening [m]
L_Y_LEFT = 8  # left rail lateral irregularity [m], y right
L_Z_LEFT = 9  # left rail vertical irregularity [m], z down
L_Y_RIGHT = 10
L_Z_RIGHT = 11
L_COS_H = 12  # cos/sin of heading and cant (no trig in the time loop)
L_SIN_H = 13
L_COS_C = 14
L_SIN_C = 15
NLINE = 16

# --- LIM per bogie (nlim, NLIM) -------------------------------------------------------
M_W1 = 0
M_W2 = 1
M_GAP0 = 2  # nominal air gap [m]
M_FREF = 3  # attraction at the reference gap [N]
M_GREF = 4
M_EXP = 5  # F = F_ref (g_ref/g)^n
M_KY = 6  # lateral restoring stiffness [N/m] (negative = destabilising)
M_GMIN = 7  # gap floor of the law [m]
M_NTAB = 8  # >0: attraction from the table lim_tab[i, :n] (gap [m], force [N])
M_CAR = 9
M_TMAX = 10  # max thrust [N]
M_ON = 11  # 1 attraction on
M_POLE_PITCH = 12  # τ [m]
M_Z_REF = 13  # axle settlement of the standing vehicle (the flexible rails' static deflection) [m]
NLIM = 14

# --- couplers (ncpl, NCPL) ------------------------------------------------------------
K_A = 0
K_B = 1
K_PA = 2
K_PB = 5
K_L0 = 8
K_DX0 = 9
K_X0 = 10
K_K1 = 11
K_K2 = 12
K_C = 13
NCPL = 14

# --- global parameters (vector) -------------------------------------------------------
G_GRAVITY = 0
G_CTRL_OMEGA = 1  # speed-hold bandwidth ω [rad/s] (critically damped)
G_TRAIN_MASS = 2
G_RES_CONST = 3  # running resistance: F = c0 + c2 v² [N]
G_RES_V2 = 4
G_FLOOR_DZ = 5  # floor point z relative to car-body CoG [m] (z down)
G_FLOOR_DX = 6  # floor points at x = 0, ±dx [m]
G_NCARS = 7
G_SPEED_CONTROL = 8  # 1 thrust from the speed controller
NGP = 9

# --- recorded per-wheel aggregate (nwheel, NRW) ---------------------------------------
RW_Q = 0  # lateral force of the wheel on the rail, positive towards the field side [N]
RW_P = 1  # vertical force, compression positive [N]
RW_FY = 2  # lateral force of the rail on the wheel, track frame (y right) [N]
RW_FZ = 3  # vertical force of the rail on the wheel (z down, i.e. negative in contact) [N]
RW_YREL = 4  # wheelset lateral displacement relative to this rail [m]
RW_MAX_ANGLE = 5  # contact angle of the most steeply loaded active point [rad]
RW_NACTIVE = 6
RW_RAIL_Y = 7  # lateral displacement of the rail head under the wheel, y right [m]
RW_RAIL_Z = 8  # vertical displacement of the rail under the wheel, z down [m]
RW_RAIL_ROLL = 9  # rail roll under the wheel (about the track x axis) [rad]
NRW = 10

# --- recorded per contact point (nwheel, K, NRP) --------------------------------------
RP_NORMAL = 0
RP_ANGLE = 1
RP_CX = 2
RP_CY = 3
RP_SPIN = 4
RP_FX = 5
RP_FY = 6
RP_MZ = 7
RP_LAT_WHEEL = 8
RP_LAT_RAIL = 9
RP_SEMI_A = 10
RP_SEMI_B = 11
RP_RADIUS = 12
RP_PENETRATION = 13
RP_LEAD = 14
NRP = 15

# --- recorded per LIM (nlim, NRL) -----------------------------------------------------
RL_GAP = 0
RL_FZ = 1
RL_FY = 2
RL_FX = 3
NRL = 4

# --- status codes ---------------------------------------------------------------------
OK = 0
DIVERGED = 1  # non-finite state
DERAILED = 2  # a wheel left its rail (|y_rel| beyond the contact range)
WHEEL_LIFT = 3  # reserved
YAW_RANGE = 4  # a wheelset's yaw left the contact tables' yaw range
AIR_GAP_CLOSED = 5  # a motor touched its reaction plate (air gap <= 0); status[1] = the motor
STATUS_NAMES = {OK: "completed", DIVERGED: "diverged", DERAILED: "derailed", WHEEL_LIFT: "wheel_lift",
                YAW_RANGE: "yaw_out_of_range", AIR_GAP_CLOSED: "air_gap_closed"}

# --- flexible track (trk: nwin, NTK): the rails' kept eigenmodes in one window per car -----------
# q holds, after the lumped rail DOFs, per window r modal coordinates of the left rail then r of
# the right (backend.physics.track.flexible.coupling); with TK_ON the lumped rail DOFs stay at
# rest. Row 0 holds the fields shared by all windows (TK_ON, TK_MODES, TK_DX, TK_NGRID, TK_BLOCK,
# TK_HEAD); TK_OFFSET, TK_X0, TK_LEAD_OFFSET are per window.
TK_ON = 0
TK_MODES = 1  # r: kept modes per rail
TK_OFFSET = 2  # index in q of the left rail's first modal coordinate
TK_X0 = 3  # chainage of the window's start [m] (moves on by whole fastener spans)
TK_DX = 4  # spacing of the mode-shape grid [m]
TK_NGRID = 5
TK_BLOCK = 6  # 4 entries: first lateral, vertical, roll mode and the end (blocks of the r modes)
TK_HEAD = 10  # height of the rail head's top above the rail's torsion axis [m]
TK_LENGTH = 11  # window length [m]
TK_SPAN = 12  # fastener spacing [m]
TK_SHIFT_SPANS = 13  # spans the window moves on at a time
TK_FRONT = 14  # the window moves on when the leading wheel comes closer than this to its end [m]
TK_LEAD_OFFSET = 15  # chainage offset of the leading wheelset from the reference chainage [m]
NTK = 16
# per-wheel work row (nwheel, NTW): rail motion under the wheel, then the wheel's load on the rail
TW_Y, TW_Z, TW_PHI, TW_VY, TW_VZ, TW_VPHI = 0, 1, 2, 3, 4, 5
TW_FY, TW_FZ, TW_MX = 6, 7, 8  # load on the rail [N, N, N m] (+y, +z down, +roll)
TW_X = 9  # wheel position in the window [m]
NTW = 10
