"""Layouts shared by the compiled kernel's modules: the base-motion and gyro modes, and the
slots of the flat ``ints``, ``reals`` and accumulator arrays (see :func:`gimbalstab.sim.kernel.advance`)."""

BASE_NONE = 0  # theta_dot_B = 0
BASE_MODAL = 1  # eq. (17) recursion in the kernel
BASE_RECORD = 2  # a given record of theta_dot_B per substep boundary (N substeps + 1)

GYRO_DRAW = 0  # z = eg (cmd - K_G x4) + v, v ~ N(0, nsd^2) drawn in the kernel (nsd = 0: none)
GYRO_RECORD = 1  # z = eg (cmd - K_G Q(gain x4 + rate_error_k)) + voltage_k, from a record

# Layout of ints and reals (see advance).
I_M, I_FCODE, I_BMODE, I_DIAG, I_REC, I_REC_BASE, I_REC_SUB, I_JS, I_SPLIT, I_GMODE, I_LOS, I_STICK = range(12)
I_CLOSED = 12
I_GYRO = 13  # index of the truth state the gyro reads
N_INTS = 14
R_T, R_KCKT, R_EG, R_KG, R_UMAX, R_AMP, R_START, R_DISCARD, R_BSD, R_NSD, R_H = range(11)
R_GGAIN, R_GQUANT, R_CG, R_WB, R_WA = range(11, 16)
N_REALS = 16

# Layout of the per-run accumulator row (statistics over t >= discard, t < diverged_at).
ACC_N, ACC_LOS2, ACC_LOSMAX, ACC_GY2, ACC_U2, ACC_SAT = 0, 1, 2, 3, 4, 5
ACC_E2, ACC_FH, ACC_F, ACC_FH2, ACC_F2, ACC_FHF = 6, 7, 8, 9, 10, 11
N_ACC = 12
