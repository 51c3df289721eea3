"""The C99 source of the self-tuning LQG, as a :class:`string.Template` (filled by :mod:`.c_emit`).

The header is :mod:`.c_header`. The step is :meth:`gimbalstab.selftune.SelfTuningLQG.step`
operation by operation: the bank of :class:`~gimbalstab.selftune.ModeFrequencyEstimator`, the interpolated scheduled LQG and the
fallback as :class:`~gimbalstab.controllers.PaperLQG` runs them, then the
:class:`~gimbalstab.selftune.Supervisor`. Its input gate is the fixed-gain one
(:data:`gimbalstab.codegen.templates.INPUT_GATE`).
"""

from __future__ import annotations

from string import Template

from gimbalstab.codegen.templates import INPUT_GATE

SOURCE = Template(
    """$provenance
#include <math.h> /* isfinite, fabs, HUGE_VAL; sqrt (link with -lm where it is not built in) */

#include "$name.h"

$tables
static const ${name}_real ERROR_GAIN = $error_gain; /* the 10 of eq. (3), V/V */
static const ${name}_real U_MAX = $u_max_literal; /* V */
static const ${name}_real Z_LIMIT = $z_limit_literal; /* V: |z| beyond is an input fault */
static const ${name}_real CMD_LIMIT = $cmd_limit_literal; /* V: |cmd| beyond is an input fault */
static const ${name}_real U_SAFE = $u_safe_literal; /* V: the output after a state fault */
static const ${name}_real NOMINAL_HZ = $nominal_literal; /* Hz: the scheduled frequency after a reset */
static const ${name}_real LAMBDA = $lam; /* the likelihoods' forgetting factor */
static const ${name}_real ONE_MINUS_LAMBDA = $one_minus_lam;
static const ${name}_real LAMBDA_FAST = $lam_fast; /* the change detector's */
static const ${name}_real CHANGE_THRESHOLD = $change_threshold; /* nats */
static const ${name}_real WATCH_LAMBDA = $watch_lam; /* the watchdog's innovation memory, exp(-T / return_time) */
static const ${name}_real WATCH_ONE_MINUS_LAMBDA = $watch_one_minus_lam;
static const ${name}_real STEP_LIMIT = $step_limit; /* Hz per sample: the rate limit */
static const ${name}_real INNOVATION_LIMIT = $innovation_limit_literal;
static const ${name}_real SPREAD_LIMIT = $spread_limit_literal; /* Hz */
static const ${name}_real SETTLE_TOLERANCE = $settle_tolerance; /* Hz */
static const ${name}_real MIN_EXCITATION = $min_excitation_literal; /* V^2 */
static const ${name}_real RETURN_THRESHOLD = $return_threshold; /* s: trusted this long, the scheduled LQG acts */
static const ${name}_real PERIOD = $period_literal; /* T, s */

/* sum_j a_j b_j over the ORDER states, left to right. */
static ${name}_real ${name}_dot(const ${name}_real *a, const ${name}_real *b)
{
    ${name}_real acc = a[0] * b[0];
    int j;
    for (j = 1; j < ${NAME}_ORDER; ++j) {
        acc += a[j] * b[j];
    }
    return acc;
}

/* One Kalman filter, eqs. (11), (10): x_bar = A_d x_hat + B_0 u, nu = z - C x_bar - 10 cmd,
   x_hat = x_bar + K nu (A_d row-major); returns nu, V. ez is 10 cmd. */
static ${name}_real ${name}_filter(${name}_real *x_hat, const ${name}_real *Ad, const ${name}_real *B0,
                                   const ${name}_real *C, const ${name}_real *K, ${name}_real z,
                                   ${name}_real ez, ${name}_real u)
{
    ${name}_real x_bar[${NAME}_ORDER];
    ${name}_real nu;
    int j;
    for (j = 0; j < ${NAME}_ORDER; ++j) {
        x_bar[j] = ${name}_dot(&Ad[j * ${NAME}_ORDER], x_hat) + B0[j] * u; /* eq. (11) */
    }
    nu = z - ${name}_dot(C, x_bar) - ez;
    for (j = 0; j < ${NAME}_ORDER; ++j) {
        x_hat[j] = x_bar[j] + K[j] * nu; /* eq. (10) */
    }
    return nu;
}

/* The first index of the largest of v[0..GRID-1]. */
static int ${name}_argmax(const ${name}_real *v)
{
    int i, best = 0;
    for (i = 1; i < ${NAME}_GRID; ++i) {
        if (v[i] > v[best]) {
            best = i;
        }
    }
    return best;
}

/* The estimate: the peak of the parabola through L at the best filter and its neighbours,
   and the spread sqrt(-1 / L'') of its curvature. */
static void ${name}_refine(${name}_state *s, int best)
{
    const ${name}_real *L = s->L;
    const ${name}_real *g = GRID_HZ;
    int i = best < 1 ? 1 : (best > ${NAME}_GRID - 2 ? ${NAME}_GRID - 2 : best);
    ${name}_real h_lo = g[i] - g[i - 1], h_hi = g[i + 1] - g[i];
    ${name}_real slope_lo = (L[i] - L[i - 1]) / h_lo, slope_hi = (L[i + 1] - L[i]) / h_hi;
    ${name}_real curvature = 2.0 * (slope_hi - slope_lo) / (h_lo + h_hi);
    ${name}_real slope = (slope_lo * h_hi + slope_hi * h_lo) / (h_lo + h_hi);
    if (curvature < 0.0) {
        ${name}_real peak = g[i] - slope / curvature;
        ${name}_real lo = best > 0 ? g[best] - h_lo : g[0];
        ${name}_real hi = best < ${NAME}_GRID - 1 ? g[best] + h_hi : g[${NAME}_GRID - 1];
        ${name}_real e = (lo > peak) ? lo : peak;
        s->estimate_hz = (hi < e) ? hi : e;
        s->spread_hz = sqrt(-1.0 / curvature);
    } else {
        s->estimate_hz = g[best];
        s->spread_hz = HUGE_VAL;
    }
}

/* 1. The bank: every filter, its likelihoods, the change detector, the excitation and the
   estimate. Returns the most likely filter. */
static int ${name}_bank(${name}_state *s, ${name}_real z, ${name}_real ez)
{
    ${name}_real nu, score, du;
    int i, slow, fast;
    for (i = 0; i < ${NAME}_GRID; ++i) {
        nu = ${name}_filter(s->x_bank[i], AD[i], B0[i], C[i], K[i], z, ez, s->u);
        s->nu[i] = nu;
        score = -0.5 * (nu * nu / S[i] + LOG_S[i]); /* Gaussian log-likelihood of nu, S = C P C' + R_d */
        s->L[i] = LAMBDA * s->L[i] + score;
        s->F[i] = LAMBDA_FAST * s->F[i] + score;
    }
    slow = ${name}_argmax(s->L);
    fast = ${name}_argmax(s->F);
    if (s->F[fast] - s->F[slow] > CHANGE_THRESHOLD) { /* the short memory rejects the long one's choice */
        for (i = 0; i < ${NAME}_GRID; ++i) {
            s->L[i] = s->F[i];
        }
        s->n_changes++;
        slow = fast;
    }
    du = s->u - s->u_prev;
    s->u_prev = s->u;
    s->excitation = LAMBDA * s->excitation + ONE_MINUS_LAMBDA * du * du;
    ${name}_refine(s, slow);
    return slow;
}

/* f clamped to the schedule's range. */
static ${name}_real ${name}_clamp(${name}_real f)
{
    ${name}_real c = (GRID_HZ[0] > f) ? GRID_HZ[0] : f;
    return (GRID_HZ[${NAME}_GRID - 1] < c) ? GRID_HZ[${NAME}_GRID - 1] : c;
}

/* The first check that distrusts the estimate or the scheduled LQG, 0 if none. */
static unsigned int ${name}_distrust(const ${name}_state *s)
{
    if (!(s->innovation_ratio <= INNOVATION_LIMIT)) {
        return ${NAME}_DISTRUST_INNOVATION;
    }
    if (!(GRID_HZ[0] < s->estimate_hz && s->estimate_hz < GRID_HZ[${NAME}_GRID - 1])) {
        return ${NAME}_DISTRUST_RANGE;
    }
    if (!(s->spread_hz <= SPREAD_LIMIT)) {
        return ${NAME}_DISTRUST_SPREAD;
    }
    if (!(s->excitation >= MIN_EXCITATION)) {
        return ${NAME}_DISTRUST_EXCITATION;
    }
    return 0u;
}

static void ${name}_switch(${name}_state *s, unsigned int scheduled, unsigned int reason)
{
    s->scheduled = scheduled;
    s->trusted_for = 0.0;
    s->switch_k = s->k;
    s->n_switches++;
    if (!scheduled) {
        s->reason = reason;
        s->n_fallbacks++;
    }
}

/* 3. The supervisor: the watchdog's innovation powers, the rate limit, and the decision. */
static void ${name}_supervise(${name}_state *s, ${name}_real nu_best, ${name}_real nu_sched)
{
    ${name}_real target, step;
    unsigned int reason;
    int settled;
    s->power = WATCH_LAMBDA * s->power + WATCH_ONE_MINUS_LAMBDA * (nu_sched * nu_sched);
    s->reference = WATCH_LAMBDA * s->reference + WATCH_ONE_MINUS_LAMBDA * (nu_best * nu_best);
    s->innovation_ratio = (s->reference > 0.0) ? s->power / s->reference : 1.0;
    target = ${name}_clamp(s->estimate_hz);
    step = target - s->frequency_hz;
    step = (-STEP_LIMIT > step) ? -STEP_LIMIT : step;
    step = (STEP_LIMIT < step) ? STEP_LIMIT : step;
    s->frequency_hz += step;
    reason = ${name}_distrust(s);
    if (s->scheduled) {
        if (reason) {
            ${name}_switch(s, 0u, reason);
        }
    } else {
        settled = fabs(target - s->frequency_hz) <= SETTLE_TOLERANCE;
        s->trusted_for = (!reason && settled) ? s->trusted_for + PERIOD : 0.0;
        if (s->trusted_for >= RETURN_THRESHOLD) {
            ${name}_switch(s, 1u, 0u);
        }
    }
    s->k++;
}

/* The clean state of a reset and of the first accepted sample after an outage. */
static void ${name}_restart(${name}_state *s)
{
    int i, j;
    for (i = 0; i < ${NAME}_GRID; ++i) {
        for (j = 0; j < ${NAME}_ORDER; ++j) {
            s->x_bank[i][j] = 0.0;
        }
        s->nu[i] = 0.0;
        s->L[i] = 0.0;
        s->F[i] = 0.0;
    }
    for (j = 0; j < ${NAME}_ORDER; ++j) {
        s->x_sched[j] = 0.0;
        s->x_fallback[j] = 0.0;
    }
    s->u = 0.0;
    s->u_prev = 0.0;
    s->excitation = 0.0;
    s->estimate_hz = NOMINAL_HZ;
    s->spread_hz = HUGE_VAL;
    s->frequency_hz = ${name}_clamp(NOMINAL_HZ);
    s->power = 0.0;
    s->reference = 0.0;
    s->innovation_ratio = 1.0;
    s->trusted_for = 0.0;
    s->scheduled = 0u;
    s->reason = 0u;
    s->k = 0ul;
    s->switch_k = 0ul;
    s->outage = 0u;
}

void ${name}_init(${name}_state *s)
{
    ${name}_reset(s);
    s->n_faults = s->n_outages = s->n_switches = s->n_fallbacks = s->n_changes = 0ul;
}

void ${name}_reset(${name}_state *s)
{
    ${name}_restart(s);
    s->u_last = U_SAFE;
    s->fault = 0u;
}

${name}_real ${name}_step(${name}_state *s, ${name}_real z, ${name}_real cmd)
{
    ${name}_real Ad[${NAME}_ORDER * ${NAME}_ORDER], b0[${NAME}_ORDER], c[${NAME}_ORDER], k[${NAME}_ORDER];
    ${name}_real g[${NAME}_ORDER];
    ${name}_real ez, f, t, t1, g_u, g_c, nu_sched, u_lin, u_lin_fallback, u, u_fallback;
    int i, j, best, above;

"""
    + INPUT_GATE
    + """
    ez = ERROR_GAIN * cmd;
    best = ${name}_bank(s, z, ez);

    /* 2. The scheduled LQG at last sample's frequency: (1 - t) a + t b of every matrix of the two
       designs around it (a scalar only where they differ), and the fallback. */
    f = ${name}_clamp(s->frequency_hz);
    above = 0;
    for (j = 0; j < ${NAME}_GRID; ++j) {
        above += GRID_HZ[j] <= f;
    }
    i = above < 1 ? 0 : (above - 1 > ${NAME}_GRID - 2 ? ${NAME}_GRID - 2 : above - 1); /* searchsorted - 1 */
    t = (f - GRID_HZ[i]) / (GRID_HZ[i + 1] - GRID_HZ[i]);
    t1 = 1.0 - t;
    for (j = 0; j < ${NAME}_ORDER * ${NAME}_ORDER; ++j) {
        Ad[j] = t1 * AD[i][j] + t * AD[i + 1][j];
    }
    for (j = 0; j < ${NAME}_ORDER; ++j) {
        b0[j] = t1 * B0[i][j] + t * B0[i + 1][j];
        c[j] = t1 * C[i][j] + t * C[i + 1][j];
        k[j] = t1 * K[i][j] + t * K[i + 1][j];
        g[j] = t1 * G[i][j] + t * G[i + 1][j];
    }
    g_u = (G_U[i] != G_U[i + 1]) ? t1 * G_U[i] + t * G_U[i + 1] : G_U[i];
    g_c = (G_C[i] != G_C[i + 1]) ? t1 * G_C[i] + t * G_C[i + 1] : G_C[i];
    nu_sched = ${name}_filter(s->x_sched, Ad, b0, c, k, z, ez, s->u);
    u_lin = -${name}_dot(g, s->x_sched) - g_u * s->u + g_c * cmd; /* eq. (16) */
    (void)${name}_filter(s->x_fallback, FB_AD, FB_B0, FB_C, FB_K, z, ez, s->u);
    u_lin_fallback = -${name}_dot(FB_G, s->x_fallback) - FB_G_U * s->u + FB_G_C * cmd; /* eq. (16) */
    if (!(isfinite(u_lin) && isfinite(u_lin_fallback))) {
        s->fault |= ${NAME}_FAULT_STATE;
        s->n_faults++;
        s->u_last = U_SAFE;
        return U_SAFE;
    }
    u = (u_lin > U_MAX) ? U_MAX : ((u_lin < -U_MAX) ? -U_MAX : u_lin);
    u_fallback = (u_lin_fallback > U_MAX) ? U_MAX : ((u_lin_fallback < -U_MAX) ? -U_MAX : u_lin_fallback);

    ${name}_supervise(s, s->nu[best], nu_sched);
    u = s->scheduled ? u : u_fallback;
    s->u = u; /* every filter and both LQGs predict with the applied control */
    s->u_last = u;
    return u;
}
"""
)
