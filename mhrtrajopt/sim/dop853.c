/* One phase of the hybrid simulator in C: SciPy's DOP853 with its event location.
 *
 * This is a transcription of what scipy.integrate.solve_ivp(method="DOP853",
 * events=..., dense_output=True) does (scipy/integrate/_ivp/rk.py, common.py,
 * ivp.py and scipy/optimize/Zeros/brentq.c): the same Butcher tableau (the
 * coefficients are written in by mhrtrajopt.sim.compiled from
 * scipy.integrate._ivp.dop853_coefficients, as exact hexadecimal literals),
 * the same initial step, error norm, step-size controller and dense output,
 * and brentq (xtol = rtol = 4 eps) on the dense output for the events. The
 * right-hand side, guards and path checks are CasADi-generated C of the
 * model's own Functions (compiled together with this file); nothing here is
 * a second copy of the model. The policy is a piecewise-constant command
 * (a constant, or one of two commands chosen by a state threshold or a
 * phase-time threshold) that Python computed from the policy itself, or a
 * played-back schedule: a piecewise polynomial of (U1, U2) in the normalised
 * phase time, evaluated as scipy.interpolate.PPoly.__call__ evaluates it
 * (scipy/interpolate/_ppoly.pyx: find_interval_ascending, evaluate_poly1), or
 * the control package's cascade PD law on the state with such a feed-forward
 * (the same operations in the same order as control.controller._Law.command).
 *
 * Compile with -ffp-contract=off (no fused multiply-adds), so the elementwise
 * arithmetic is the IEEE double arithmetic NumPy does. The matrix-vector
 * products, the one matrix product and the dot products of the norms go
 * through NumPy's own BLAS (its cblas_dgemv, cblas_dgemm and cblas_ddot,
 * called with the arguments numpy.dot passes), because SciPy's error estimate
 * K.T @ E5 cancels about ten digits: any other summation order moves the step
 * sizes by ~1e-7 relative, and a right-hand side that jumps (a thrust command
 * switched by the state) then changes the results by ~1e-8. Without those
 * functions (Problem.blas_gemv == 0) plain loops are used.
 */
#include <math.h>
#include <string.h>

typedef long long int sim_int;
typedef int (*sim_fun)(const double **arg, double **res, sim_int *iw, double *w, int mem);

#define NS 12        /* N_STAGES */
#define NSE 16       /* N_STAGES_EXTENDED */
#define NPOW 7       /* INTERPOLATOR_POWER */
#define MAXN 64      /* most states */
#define MAXE 16      /* most events */
#define MAXROWS 64   /* most path-check rows */
#define MAXARG 64    /* most arguments / results of a generated function (sz_arg, sz_res) */

/* @COEFFICIENTS@ */

enum { EV_GUARD = 0, EV_CHECK = 1, EV_SWITCH_STATE = 2, EV_SWITCH_TIME = 3 };
enum { POL_CONSTANT = 0, POL_STATE_GE = 1, POL_TIME_LT = 2, POL_PLAYBACK = 3, POL_CASCADE = 4 };
enum { FB_FEEDFORWARD = 0, FB_DROP = 1, FB_REBOUND = 2 };
/* the parameters of POL_CASCADE, in Problem.fb (mhrtrajopt.sim.compiled_policy.CascadeLaw) */
enum { FB_ATT_KP = 0, FB_ATT_KD, FB_POS_KP, FB_POS_KD, FB_KX, FB_KV, FB_REF0, FB_REF1, FB_REF2, FB_X_REF,
       FB_MAX_TILT, FB_S, FB_R, FB_PAIR_MAX, FB_BURST_U1, FB_BURST_ON, FB_BURST_PERIOD,
       FB_SCALE, FB_U1_MAX, FB_DELTA, FB_N };
enum { OK_FINISHED = 0, OK_EVENT = 1, ERR_STEP = -1, ERR_CAPACITY = -2, ERR_SIGN = -3, ERR_CONVERGE = -4,
       ERR_NAN = -5 };

typedef struct {
    int n, nx, nact, nquad;
    int lag;
    double tau;
    const double *p;
    const double *c;
    void *step;            /* (x, F, p, c) -> (xdot, rates, check rows, check scales) */
    int n_rows, n_scales;
    double *w;
    sim_int *iw;
    int pol_kind, pol_state;
    double pol_threshold, t0;
    const double *cmd_on;
    const double *cmd_off;
    int n_ev;
    int ev_kind[MAXE], ev_index[MAXE], ev_row0[MAXE], ev_nrows[MAXE], ev_scale[MAXE], ev_forces[MAXE];
    double ev_threshold[MAXE], ev_direction[MAXE], ev_shift[MAXE];
    void *guard[MAXE];     /* (x, F, p, c) -> g */
    double rtol, atol, check_rtol;
    void *blas_gemv, *blas_gemm, *blas_dot;   /* NumPy's cblas functions, or 0 */
    int blas_ilp64;                           /* their integers are 64-bit */
    /* POL_PLAYBACK: (U1, U2) = PPoly(clip((t - t0) / pb_duration, 0, 1)), U1 floored at 0, then
     * F = clip(cmd_matrix (U1, U2), 0, cmd_limit) (PhaseKernel.command) */
    int pb_m, pb_k;                           /* intervals, polynomial order (coefficients per interval) */
    double pb_duration;                       /* the phase's duration [s] */
    const double *pb_x;                       /* pb_m + 1 ascending breakpoints */
    const double *pb_c;                       /* coefficients, C order of shape (pb_k, pb_m, 2) */
    const double *cmd_matrix;                 /* nact x 2, row-major */
    double cmd_limit;                         /* largest actuator force [N] */
    /* POL_CASCADE: the cascade PD law on the state (mhrtrajopt.control.controller._Law.command) with the
     * feed-forward (U1_ff, U2_ff) played back as POL_PLAYBACK plays it, then the mixer and the command map */
    int fb_mode;                              /* FB_FEEDFORWARD, FB_DROP or FB_REBOUND */
    int fb_ref, fb_placement, fb_sqrt;        /* a drop tilt reference, a placement feedback, sqrt shaping */
    int fb_burst;                             /* the feed-forward is a timed burst (FB_BURST_*), not pb_* */
    int fb_scale, fb_trim;                    /* then scaled (FB_SCALE, FB_U1_MAX), trimmed (FB_DELTA) */
    int fb_index[4];                          /* state index of theta, omega, x, vx (-1: 0.0) */
    double fb[FB_N];
} Problem;

enum { CblasRowMajor = 101, CblasColMajor = 102, CblasNoTrans = 111 };
typedef void (*gemv64_t)(int, int, long long, long long, double, const double *, long long, const double *,
                         long long, double, double *, long long);
typedef void (*gemv32_t)(int, int, int, int, double, const double *, int, const double *, int, double, double *,
                         int);
typedef void (*gemm64_t)(int, int, int, long long, long long, long long, double, const double *, long long,
                         const double *, long long, double, double *, long long);
typedef void (*gemm32_t)(int, int, int, int, int, int, double, const double *, int, const double *, int, double,
                         double *, int);
typedef double (*dot64_t)(long long, const double *, long long, const double *, long long);
typedef double (*dot32_t)(int, const double *, int, const double *, int);

/* numpy.dot(K[:s].T, a[:s]) with K (s x n, row stride n): a daxpy for s = 1, else a column-major dgemv. */
static void mat_vec(const Problem *P, int n, int s, const double *K, const double *a, double *out) {
    int i, j;
    for (i = 0; i < n; i++) out[i] = 0.0;
    if (s == 1) {
        for (i = 0; i < n; i++) out[i] = a[0] * K[i];
    } else if (P->blas_gemv && P->blas_ilp64) {
        ((gemv64_t)P->blas_gemv)(CblasColMajor, CblasNoTrans, n, s, 1.0, K, n, a, 1, 0.0, out, 1);
    } else if (P->blas_gemv) {
        ((gemv32_t)P->blas_gemv)(CblasColMajor, CblasNoTrans, n, s, 1.0, K, n, a, 1, 0.0, out, 1);
    } else {
        for (i = 0; i < n; i++) {
            double acc = 0.0;
            for (j = 0; j < s; j++) acc += K[j * n + i] * a[j];
            out[i] = acc;
        }
    }
}

/* numpy.dot(D, K): D (r x k) and K (k x n), row-major: a dgemm. */
static void mat_mat(const Problem *P, int r, int k, int n, const double *D, const double *K, double *out) {
    int i, j, l;
    for (i = 0; i < r * n; i++) out[i] = 0.0;
    if (P->blas_gemm && P->blas_ilp64) {
        ((gemm64_t)P->blas_gemm)(CblasRowMajor, CblasNoTrans, CblasNoTrans, r, n, k, 1.0, D, k, K, n, 0.0, out, n);
    } else if (P->blas_gemm) {
        ((gemm32_t)P->blas_gemm)(CblasRowMajor, CblasNoTrans, CblasNoTrans, r, n, k, 1.0, D, k, K, n, 0.0, out, n);
    } else {
        for (i = 0; i < r; i++)
            for (j = 0; j < n; j++) {
                double acc = 0.0;
                for (l = 0; l < k; l++) acc += D[i * k + l] * K[l * n + j];
                out[i * n + j] = acc;
            }
    }
}

/* x.dot(x) as numpy's DOUBLE_dot does it: 0.0 + cblas_ddot. */
static double dot_self(const Problem *P, int n, const double *x) {
    double s = 0.0;
    int i;
    if (P->blas_dot && P->blas_ilp64) return s + ((dot64_t)P->blas_dot)(n, x, 1, x, 1);
    if (P->blas_dot) return s + ((dot32_t)P->blas_dot)(n, x, 1, x, 1);
    for (i = 0; i < n; i++) s += x[i] * x[i];
    return s;
}

typedef struct {
    int capacity;          /* most steps */
    double *ts;            /* capacity + 1 output times */
    double *ys;            /* (capacity + 1) x n output states */
    double *step_t0;       /* capacity: t_old of each step */
    double *step_t1;       /* capacity: t of each step */
    double *dense;         /* capacity x NPOW x n: the dense-output coefficients F of each step */
    int n_points, n_steps, event;
    double t_event, t_fail;
    double *y_event;       /* n */
} Output;

/* scipy.interpolate._ppoly.find_interval_ascending (prev_interval 0, extrapolate): the interval i with
 * x[i] <= xval < x[i + 1], the last one closed on the right; -1 for nan. */
static int find_interval(const double *x, int nx, double xval) {
    int interval = 0, low, high, mid;
    double a = x[0], b = x[nx - 1];
    if (!(a <= xval && xval <= b)) {
        if (xval < a) return 0;
        if (xval > b) return nx - 2;
        return -1;
    }
    if (xval == b) return nx - 2;
    if (xval >= x[interval]) { low = interval; high = nx - 2; }
    else { low = 0; high = interval; }
    if (xval < x[low + 1]) high = low;
    while (low < high) {
        mid = (high + low) / 2;
        if (xval < x[mid]) high = mid;
        else if (xval >= x[mid + 1]) low = mid + 1;
        else { low = mid; break; }
    }
    return low;
}

/* The played-back (U1, U2) at phase time t (ocp.verify.PlaybackPolicy: U1 floored at 0). */
static void playback_u(const Problem *P, double t, double *U) {
    double tau, s, u[2];
    int i, j, kp, k = P->pb_k, m = P->pb_m;
    if (P->pb_duration > 0) {  /* min(max(t / duration, 0.0), 1.0) */
        tau = (t - P->t0) / P->pb_duration;
        if (0.0 > tau) tau = 0.0;
        if (1.0 < tau) tau = 1.0;
    } else {
        tau = 1.0;
    }
    i = find_interval(P->pb_x, m + 1, tau);
    if (i < 0) {
        u[0] = u[1] = NAN;
    } else {
        s = tau - P->pb_x[i];
        for (j = 0; j < 2; j++) {  /* evaluate_poly1 (dx = 0): sum of c[k - 1 - kp] s^kp, powers accumulated */
            double res = 0.0, z = 1.0;
            for (kp = 0; kp < k; kp++) {
                res = res + P->pb_c[((size_t)(k - kp - 1) * m + i) * 2 + j] * z * 1.0;
                if (kp < k - 1) z *= s;
            }
            u[j] = res;
        }
    }
    U[0] = (u[0] > 0.0) ? u[0] : 0.0;  /* max(0.0, float(u1)) */
    U[1] = u[1];
}

/* PhaseKernel.command: min(max(a U1 + b U2, 0.0), limit) per actuator, into buf. */
static const double *command_map(const Problem *P, double U1, double U2, double *buf) {
    int a;
    for (a = 0; a < P->nact; a++) {
        double v = P->cmd_matrix[2 * a] * U1 + P->cmd_matrix[2 * a + 1] * U2;
        if (0.0 > v) v = 0.0;
        if (P->cmd_limit < v) v = P->cmd_limit;
        buf[a] = v;
    }
    return buf;
}

/* The played-back command at phase time t into buf (ocp.verify.PlaybackPolicy, then PhaseKernel.command). */
static const double *playback(const Problem *P, double t, double *buf) {
    double U[2];
    playback_u(P, t, U);
    return command_map(P, U[0], U[1], buf);
}

/* Python's min(max(v, lo), hi) on floats: max keeps v unless lo > v, min keeps it unless hi < it. */
static double clip(double v, double lo, double hi) {
    if (lo > v) v = lo;
    if (hi < v) v = hi;
    return v;
}

static double field(const Problem *P, const double *y, int which) {
    int i = P->fb_index[which];
    return i >= 0 ? y[i] : 0.0;
}

/* The cascade law (control.controller._Law.command and mix, the same operations in the same order) on
 * (theta, omega, x, vx) at time t: the mixed (U1, U2) [N] and the linear and shaped PD outputs (0 in stance). */
static void law_u(const Problem *P, double t, double theta, double omega, double x, double vx, double *out,
                  double *pd, double *shaped) {
    const double *f = P->fb;
    double U[2], U1, U2, theta_d = 0.0, v_lin = 0.0, n, v = 0.0, a;
    if (P->fb_burst) {  /* control.feedforward.TimedReboundFeedForward: U1 min(max((on - t) / period, 0), 1) */
        U[0] = f[FB_BURST_U1] * clip((f[FB_BURST_ON] - (t - P->t0)) / f[FB_BURST_PERIOD], 0.0, 1.0);
        U[1] = 0.0;
    } else {
        playback_u(P, t, U);
    }
    /* control.feedforward.TrimmedFeedForward on that base: min(U1 scale, U1_max), min(max(U1 + delta, 0), U1_max) */
    if (P->fb_scale) {
        U[0] = U[0] * f[FB_SCALE];
        if (f[FB_U1_MAX] < U[0]) U[0] = f[FB_U1_MAX];
    }
    if (P->fb_trim) U[0] = clip(U[0] + f[FB_DELTA], 0.0, f[FB_U1_MAX]);
    U1 = U[0];
    U2 = U[1];
    if (P->fb_mode != FB_FEEDFORWARD) {
        if (P->fb_mode == FB_DROP) {
            if (P->fb_ref) {
                double tp = t - P->t0;
                theta_d = f[FB_REF0] + f[FB_REF1] * tp + f[FB_REF2] * tp * tp;
            }
            if (P->fb_placement) theta_d += f[FB_KX] * (x - f[FB_X_REF]) + f[FB_KV] * vx;
            theta_d = clip(theta_d, -f[FB_MAX_TILT], f[FB_MAX_TILT]);
        } else {
            double u_x = f[FB_POS_KP] * (f[FB_X_REF] - x) - f[FB_POS_KD] * vx;
            theta_d = -clip(u_x, -f[FB_MAX_TILT], f[FB_MAX_TILT]);
        }
        v_lin = f[FB_ATT_KP] * (theta_d - theta) - f[FB_ATT_KD] * omega;
        n = clip(v_lin / f[FB_S], -1.0, 1.0);
        v = f[FB_R] * (P->fb_sqrt ? copysign(sqrt(fabs(n)), n) : n);
        U2 = U2 - v;
    }
    U2 = clip(U2, -f[FB_PAIR_MAX], f[FB_PAIR_MAX]);  /* mix: attitude priority */
    a = fabs(U2);
    U1 = clip(U1, a, 2.0 * f[FB_PAIR_MAX] - a);
    out[0] = U1;
    out[1] = U2;
    *pd = v_lin;
    *shaped = v;
}

/* The continuous cascade on the true state, then the command map. */
static const double *cascade(const Problem *P, double t, const double *y, double *buf) {
    double U[2], pd, shaped;
    law_u(P, t, field(P, y, 0), field(P, y, 1), field(P, y, 2), field(P, y, 3), U, &pd, &shaped);
    return command_map(P, U[0], U[1], buf);
}

/* The commanded actuator forces at (t, y); buf (nact) holds a computed command. */
static const double *command(const Problem *P, double t, const double *y, double *buf) {
    if (P->pol_kind == POL_STATE_GE) return (y[P->pol_state] >= P->pol_threshold) ? P->cmd_on : P->cmd_off;
    if (P->pol_kind == POL_TIME_LT) return ((t - P->t0) < P->pol_threshold) ? P->cmd_on : P->cmd_off;
    if (P->pol_kind == POL_PLAYBACK) return playback(P, t, buf);
    if (P->pol_kind == POL_CASCADE) return cascade(P, t, y, buf);
    return P->cmd_on;
}

static void eval_step(const Problem *P, const double *x, const double *F, double *xdot, double *rates,
                      double *rows, double *scales) {
    const double *arg[MAXARG];
    double *res[MAXARG];
    memset(arg, 0, sizeof(arg));
    memset(res, 0, sizeof(res));
    arg[0] = x; arg[1] = F; arg[2] = P->p; arg[3] = P->c;
    res[0] = xdot; res[1] = rates; res[2] = rows; res[3] = scales;
    ((sim_fun)P->step)(arg, res, P->iw, P->w, 0);
}

/* The right-hand side: the model's dynamics and energy rates, and the motor lag. */
static void rhs(const Problem *P, double t, const double *y, double *out) {
    double rows[MAXROWS], scales[MAXROWS], buf[MAXN];
    const double *cmd = command(P, t, y, buf);
    const double *F = y + P->nx;
    const double *act = P->lag ? F : cmd;
    int i;
    eval_step(P, y, act, out, out + P->nx + P->nact, rows, scales);
    for (i = 0; i < P->nact; i++) out[P->nx + i] = P->lag ? (cmd[i] - F[i]) / P->tau : 0.0;
}

/* Event e at (t, y); *have says whether rows/scales already hold the path checks at this point. */
static double event_value(const Problem *P, int e, double t, const double *y, int *have, double *rows,
                          double *scales) {
    const double *cmd, *F, *act;
    double v, xdot[MAXN], rates[MAXN], buf[MAXN];
    int i, a, k;
    switch (P->ev_kind[e]) {
    case EV_GUARD: {
        const double *arg[MAXARG];
        double *res[MAXARG];
        memset(arg, 0, sizeof(arg));
        memset(res, 0, sizeof(res));
        F = y + P->nx;
        act = F;
        if (P->ev_forces[e]) act = P->lag ? F : command(P, t, y, buf);
        arg[0] = y; arg[1] = act; arg[2] = P->p; arg[3] = P->c;
        res[0] = &v;
        ((sim_fun)P->guard[e])(arg, res, P->iw, P->w, 0);
        return v + P->ev_shift[e];
    }
    case EV_CHECK:
        if (!*have) {
            cmd = command(P, t, y, buf);
            F = y + P->nx;
            act = P->lag ? F : cmd;
            eval_step(P, y, act, xdot, rates, rows, scales);
            *have = 1;
        }
        a = P->ev_row0[e];
        v = rows[a];
        for (k = 1; k < P->ev_nrows[e]; k++) {
            if (rows[a + k] < v || isnan(rows[a + k])) v = rows[a + k];
        }
        if (isnan(rows[a])) v = rows[a];
        i = P->ev_scale[e];
        if (i >= 0) v += P->check_rtol * scales[i];
        return v + P->ev_shift[e];
    case EV_SWITCH_STATE:
        return (y[P->ev_index[e]] - P->ev_threshold[e]) + P->ev_shift[e];
    default:
        return (P->ev_threshold[e] - (t - P->t0)) + P->ev_shift[e];
    }
}

static void all_events(const Problem *P, double t, const double *y, double *g) {
    double rows[MAXROWS], scales[MAXROWS];
    int have = 0, e;
    for (e = 0; e < P->n_ev; e++) g[e] = event_value(P, e, t, y, &have, rows, scales);
}

/* Dop853DenseOutput._call_impl at one point. */
static void dense_eval(int n, double t_old, double t_new, const double *y_old, const double *F, double t,
                       double *y) {
    double h = t_new - t_old;
    double x = (t - t_old) / h;
    int i, j;
    for (j = 0; j < n; j++) y[j] = 0.0;
    for (i = 0; i < NPOW; i++) {
        const double *f = F + (NPOW - 1 - i) * n;
        double s = (i % 2 == 0) ? x : 1 - x;
        for (j = 0; j < n; j++) {
            y[j] += f[j];
            y[j] *= s;
        }
    }
    for (j = 0; j < n; j++) y[j] += y_old[j];
}

typedef struct {
    const Problem *P;
    int e, n;
    double t_old, t_new;
    const double *y_old, *F;
} EventOnStep;

static double event_on_step(double t, const EventOnStep *d) {
    double y[MAXN], rows[MAXROWS], scales[MAXROWS];
    int have = 0;
    dense_eval(d->n, d->t_old, d->t_new, d->y_old, d->F, t, y);
    return event_value(d->P, d->e, t, y, &have, rows, scales);
}

#define MIN(a, b) ((a) < (b) ? (a) : (b))

/* scipy/optimize/Zeros/brentq.c (maxiter 100); *status 0 converged, ERR_SIGN, ERR_CONVERGE or ERR_NAN. */
static double brentq(const EventOnStep *d, double xa, double xb, double xtol, double rtol, int iter, int *status) {
    double xpre = xa, xcur = xb;
    double xblk = 0., fpre, fcur, fblk = 0., spre = 0., scur = 0., sbis;
    double delta;
    double stry, dpre, dblk;
    int i;
    *status = 0;
    fpre = event_on_step(xpre, d);
    if (isnan(fpre)) { *status = ERR_NAN; return 0.; }
    fcur = event_on_step(xcur, d);
    if (isnan(fcur)) { *status = ERR_NAN; return 0.; }
    if (fpre == 0) return xpre;
    if (fcur == 0) return xcur;
    if (signbit(fpre) == signbit(fcur)) { *status = ERR_SIGN; return 0.; }
    for (i = 0; i < iter; i++) {
        if (fpre != 0 && fcur != 0 && (signbit(fpre) != signbit(fcur))) {
            xblk = xpre;
            fblk = fpre;
            spre = scur = xcur - xpre;
        }
        if (fabs(fblk) < fabs(fcur)) {
            xpre = xcur;
            xcur = xblk;
            xblk = xpre;
            fpre = fcur;
            fcur = fblk;
            fblk = fpre;
        }
        delta = (xtol + rtol * fabs(xcur)) / 2;
        sbis = (xblk - xcur) / 2;
        if (fcur == 0 || fabs(sbis) < delta) return xcur;
        if (fabs(spre) > delta && fabs(fcur) < fabs(fpre)) {
            if (xpre == xblk) {
                stry = -fcur * (xcur - xpre) / (fcur - fpre);
            } else {
                dpre = (fpre - fcur) / (xpre - xcur);
                dblk = (fblk - fcur) / (xblk - xcur);
                stry = -fcur * (fblk * dblk - fpre * dpre) / (dblk * dpre * (fblk - fpre));
            }
            if (2 * fabs(stry) < MIN(fabs(spre), 3 * fabs(sbis) - delta)) {
                spre = scur;
                scur = stry;
            } else {
                spre = sbis;
                scur = sbis;
            }
        } else {
            spre = sbis;
            scur = sbis;
        }
        xpre = xcur;
        fpre = fcur;
        if (fabs(scur) > delta) xcur += scur;
        else xcur += (sbis > 0 ? delta : -delta);
        fcur = event_on_step(xcur, d);
        if (isnan(fcur)) { *status = ERR_NAN; return 0.; }
    }
    *status = ERR_CONVERGE;
    return xcur;
}

/* common.norm: np.linalg.norm(x) / x.size ** 0.5. */
static double rms(const Problem *P, int n, const double *v) {
    return sqrt(dot_self(P, n, v)) / pow((double)n, 0.5);
}

/* common.select_initial_step (direction +1, max_step inf, error estimator order 7). */
static double initial_step(const Problem *P, double t0, const double *y0, double t_bound, const double *f0) {
    int n = P->n, i;
    double scale[MAXN], v[MAXN], y1[MAXN], f1[MAXN];
    double interval, d0, d1, d2, h0, h1, r;
    if (n == 0) return INFINITY;
    interval = fabs(t_bound - t0);
    if (interval == 0.0) return 0.0;
    for (i = 0; i < n; i++) scale[i] = P->atol + fabs(y0[i]) * P->rtol;
    for (i = 0; i < n; i++) v[i] = y0[i] / scale[i];
    d0 = rms(P, n, v);
    for (i = 0; i < n; i++) v[i] = f0[i] / scale[i];
    d1 = rms(P, n, v);
    if (d0 < 1e-5 || d1 < 1e-5) h0 = 1e-6;
    else h0 = 0.01 * d0 / d1;
    if (interval < h0) h0 = interval;
    for (i = 0; i < n; i++) y1[i] = y0[i] + (h0 * 1.0) * f0[i];
    rhs(P, t0 + h0 * 1.0, y1, f1);
    for (i = 0; i < n; i++) v[i] = (f1[i] - f0[i]) / scale[i];
    d2 = rms(P, n, v) / h0;
    if (d1 <= 1e-15 && d2 <= 1e-15) {
        h1 = 1e-6;
        if (h0 * 1e-3 > h1) h1 = h0 * 1e-3;
    } else {
        h1 = pow(0.01 / (d2 > d1 ? d2 : d1), 1.0 / 8.0);
    }
    r = 100 * h0;
    if (h1 < r) r = h1;
    if (interval < r) r = interval;
    return r;
}

/* dy = np.dot(K[:s].T, a[:s]) * h, then y + dy */
static void stage_point(const Problem *P, int n, int s, const double *K, const double *a, double h,
                        const double *y, double *out) {
    double dot[MAXN];
    int i;
    mat_vec(P, n, s, K, a, dot);
    for (i = 0; i < n; i++) out[i] = y[i] + dot[i] * h;
}

/* Integrate from t0 to t_bound (> t0) until the first event (all events are terminal). */
int sim_solve(const Problem *P, double t0, double t_bound, const double *y0, Output *O) {
    static const double MAX_FACTOR = 10, MIN_FACTOR = 0.2, SAFETY = 0.9;
    const double error_exponent = -1.0 / (7 + 1);
    const double EPS4 = 4 * 2.220446049250313e-16;
    int n = P->n, i, j, s, e;
    double K[NSE * MAXN] __attribute__((aligned(64)));   /* row j at K + j n, as NumPy's K_extended */
    double y[MAXN], f[MAXN], y_new[MAXN], tmp[MAXN], scale[MAXN], g[MAXE], g_new[MAXE];
    double d5[MAXN], d3[MAXN], v5[MAXN], v3[MAXN], DK[4 * MAXN];
    double t = t0, h_abs, h = 0.0, t_new;
    int status = -100;
    for (i = 0; i < n; i++) y[i] = y0[i];
    rhs(P, t, y, f);
    h_abs = initial_step(P, t, y, t_bound, f);
    all_events(P, t, y, g);
    O->n_points = 1;
    O->n_steps = 0;
    O->event = -1;
    O->ts[0] = t;
    memcpy(O->ys, y, n * sizeof(double));
    while (1) {
        double min_step = 10 * fabs(nextafter(t, INFINITY) - t);
        int accepted = 0, rejected = 0, finished;
        double t_old, *Fd, *y_old;
        if (h_abs < min_step) h_abs = min_step;
        while (!accepted) {
            double err5, err3, e5n, e3n, error_norm, factor;
            if (h_abs < min_step) {
                O->t_fail = t;
                return ERR_STEP;
            }
            h = h_abs * 1.0;
            t_new = t + h;
            if (1.0 * (t_new - t_bound) > 0) t_new = t_bound;
            h = t_new - t;
            h_abs = fabs(h);
            /* rk_step */
            for (i = 0; i < n; i++) K[i] = f[i];
            for (s = 1; s < NS; s++) {
                stage_point(P, n, s, K, A[s], h, y, tmp);
                rhs(P, t + C[s] * h, tmp, K + s * n);
            }
            mat_vec(P, n, NS, K, B, d5);
            for (i = 0; i < n; i++) y_new[i] = y[i] + h * d5[i];
            rhs(P, t + h, y_new, K + NS * n);
            /* the error norm (_estimate_error_norm) */
            mat_vec(P, n, NS + 1, K, E5, d5);
            mat_vec(P, n, NS + 1, K, E3, d3);
            for (i = 0; i < n; i++) {
                double ay = fabs(y[i]), ayn = fabs(y_new[i]);
                scale[i] = P->atol + (ay >= ayn || isnan(ay) ? ay : ayn) * P->rtol;
                v5[i] = d5[i] / scale[i];
                v3[i] = d3[i] / scale[i];
            }
            err5 = sqrt(dot_self(P, n, v5));
            err3 = sqrt(dot_self(P, n, v3));
            e5n = pow(err5, 2.0);
            e3n = pow(err3, 2.0);
            if (e5n == 0 && e3n == 0) error_norm = 0.0;
            else error_norm = fabs(h) * e5n / sqrt((e5n + 0.01 * e3n) * n);
            if (error_norm < 1) {
                if (error_norm == 0) factor = MAX_FACTOR;
                else {
                    factor = SAFETY * pow(error_norm, error_exponent);
                    if (!(factor < MAX_FACTOR)) factor = MAX_FACTOR;   /* min(MAX_FACTOR, ...) as Python's */
                }
                if (rejected && factor > 1) factor = 1;
                h_abs *= factor;
                accepted = 1;
            } else {
                /* max(MIN_FACTOR, SAFETY * error_norm ** error_exponent) as Python evaluates it: a NaN error
                   norm (a NaN in the right-hand side) gives MIN_FACTOR, so the step shrinks until it is too
                   small and the integration fails, as SciPy's does, instead of looping on a NaN step forever */
                factor = SAFETY * pow(error_norm, error_exponent);
                if (!(factor > MIN_FACTOR)) factor = MIN_FACTOR;
                h_abs *= factor;
                rejected = 1;
            }
        }
        /* the step is taken */
        if (O->n_steps >= O->capacity) return ERR_CAPACITY;
        t_old = t;
        t = t_new;
        y_old = O->ys + (O->n_points - 1) * n;   /* the last output point is the step's start */
        finished = 1.0 * (t - t_bound) >= 0;
        /* dense output: the extra stages and F */
        for (s = NS + 1; s < NSE; s++) {
            stage_point(P, n, s, K, A[s], h, y_old, tmp);
            rhs(P, t_old + C[s] * h, tmp, K + s * n);
        }
        Fd = O->dense + (size_t)O->n_steps * NPOW * n;
        mat_mat(P, 4, NSE, n, &D[0][0], K, DK);
        for (i = 0; i < n; i++) {
            double dy = y_new[i] - y_old[i];
            Fd[i] = dy;
            Fd[n + i] = h * K[i] - dy;
            Fd[2 * n + i] = 2 * dy - h * (K[NS * n + i] + K[i]);
        }
        for (i = 0; i < 4 * n; i++) Fd[3 * n + i] = h * DK[i];
        O->step_t0[O->n_steps] = t_old;
        O->step_t1[O->n_steps] = t;
        O->n_steps++;
        for (i = 0; i < n; i++) {
            y[i] = y_new[i];
            f[i] = K[NS * n + i];
        }
        if (finished) status = OK_FINISHED;
        /* events */
        all_events(P, t, y, g_new);
        {
            double t_root = 0.0;
            int first = -1;
            for (e = 0; e < P->n_ev; e++) {
                int up = (g[e] <= 0) && (g_new[e] >= 0);
                int down = (g[e] >= 0) && (g_new[e] <= 0);
                double dir = P->ev_direction[e];
                if ((up && dir > 0) || (down && dir < 0) || ((up || down) && dir == 0)) {
                    EventOnStep d;
                    int st;
                    double root;
                    d.P = P; d.e = e; d.n = n; d.t_old = t_old; d.t_new = t; d.y_old = y_old; d.F = Fd;
                    root = brentq(&d, t_old, t, EPS4, EPS4, 100, &st);
                    if (st != 0) {
                        O->event = e;
                        O->t_fail = t;
                        return st;
                    }
                    if (first < 0 || root < t_root) {
                        first = e;
                        t_root = root;
                    }
                }
            }
            if (first >= 0) {
                O->event = first;
                O->t_event = t_root;
                dense_eval(n, t_old, t, y_old, Fd, t_root, O->y_event);
                t = t_root;
                for (i = 0; i < n; i++) y[i] = O->y_event[i];
                status = OK_EVENT;
            }
        }
        for (e = 0; e < P->n_ev; e++) g[e] = g_new[e];
        if (O->n_points > 1 && O->ts[O->n_points - 1] == t) {
            O->n_steps--;  /* solve_ivp drops the interpolant when the output time repeats */
        } else {
            O->ts[O->n_points] = t;
            memcpy(O->ys + O->n_points * n, y, n * sizeof(double));
            O->n_points++;
        }
        if (status == OK_EVENT || status == OK_FINISHED) return status;
    }
}

/* The events at one point (the phase-start check). */
void sim_events(const Problem *P, double t, const double *y, double *g) { all_events(P, t, y, g); }

/* The commanded actuator forces at K points (phase times + t0 in t, states as rows of ys): out (K x nact). */
void sim_commands(const Problem *P, int K, const double *t, const double *ys, double *out) {
    double buf[MAXN];
    int k, a;
    for (k = 0; k < K; k++) {
        const double *cmd = command(P, t[k], ys + (size_t)k * P->n, buf);
        for (a = 0; a < P->nact; a++) out[(size_t)k * P->nact + a] = cmd[a];
    }
}

/* The right-hand side at one point (tests). */
void sim_rhs(const Problem *P, double t, const double *y, double *out) { rhs(P, t, y, out); }

/* A generated function (x, F, p, c) -> (out) at K points: X (K x nx), F (K x nact), out (K x n_out), rows. */
void sim_map(void *fn, int K, int nx, int nact, int n_out, const double *X, const double *F, const double *p,
             const double *c, double *out, double *w, sim_int *iw) {
    const double *arg[MAXARG];
    double *res[MAXARG];
    int k;
    memset(arg, 0, sizeof(arg));
    memset(res, 0, sizeof(res));
    for (k = 0; k < K; k++) {
        arg[0] = X + (size_t)k * nx; arg[1] = F + (size_t)k * nact; arg[2] = p; arg[3] = c;
        res[0] = out + (size_t)k * n_out;
        ((sim_fun)fn)(arg, res, iw, w, 0);
    }
}

/* The dense output of a segment at K times tq (as scipy's OdeSolution of Dop853DenseOutput): out (K x n).
 * ts: the n_seg + 1 breakpoints; a time on a breakpoint belongs to the segment before it (side "left"). */
void sim_dense(int n, int n_seg, const double *ts, const double *ys, const double *t0, const double *t1,
               const double *F, int K, const double *tq, double *out) {
    int k;
    for (k = 0; k < K; k++) {
        double t = tq[k];
        int lo = 0, hi = n_seg + 1, seg;
        while (lo < hi) {  /* the first index with ts[i] >= t */
            int mid = (lo + hi) / 2;
            if (ts[mid] < t) lo = mid + 1;
            else hi = mid;
        }
        seg = lo - 1;
        if (seg < 0) seg = 0;
        if (seg > n_seg - 1) seg = n_seg - 1;
        dense_eval(n, t0[seg], t1[seg], ys + (size_t)seg * n, F + (size_t)seg * NPOW * n, t, out + (size_t)k * n);
    }
}

/* ---------------------------------------------------------------------------------------------------------
 * The digital cascade controller (control.controller.SampledCascadePD) at its control ticks, in C.
 *
 * The same operations in the same order as SampledCascadePD._read_sensors, _Law.command, ControlEffort.add
 * and the actuator-delay queue of SampledCascadePD.sample, for a tick (t > 0, sensors initialised, no apex
 * loop: those are phase starts, which Python keeps), then PhaseKernel.command on the held (U1, U2). The
 * noise is the controller's own stream of standard normals (numpy's Generator.normal(0, std) is
 * 0.0 + std z). sim_solve_sampled is integrate_phase's loop of sample intervals around sim_solve.
 * --------------------------------------------------------------------------------------------------------- */
#define MAXD 64   /* longest sensor history (deque maxlen) */
#define MAXQ 64   /* longest actuator delay [ticks] */

/* the controller's state vector (mhrtrajopt.sim.compiled_sampled.STATE_LAYOUT) */
enum { SS_TICK = 0, SS_THETA_EST, SS_OMEGA, SS_X, SS_Y, SS_VX, SS_HIST, SS_QLEN, SS_HELD1, SS_HELD2, SS_E_TICKS,
       SS_E_PD2, SS_E_PDMAX, SS_E_SH2, SS_HEADER };
#define SS_THETA_H (SS_HEADER)
#define SS_X_H (SS_HEADER + MAXD)
#define SS_Y_H (SS_HEADER + 2 * MAXD)
#define SS_GYRO_H (SS_HEADER + 3 * MAXD)
#define SS_QUEUE (SS_HEADER + 4 * MAXD)
#define SS_SIZE (SS_HEADER + 4 * MAXD + 2 * MAXQ)

enum { PAUSED = 2, ERR_POLICY = -6, ERR_EDGE = -7 };

typedef struct {
    const Problem *law;      /* a POL_CASCADE problem: the law, its feed-forward, the command map; t0 = the phase start */
    double *held_on, *held_off;   /* the integration problem's cmd_on and cmd_off (nact each) */
    double period;           /* control period T [s] */
    int dead_reckoning, pitch_every, pitch_latency, mocap_every, mocap_latency, depth, delay, stance;
    int noise;               /* draw noise at all */
    double gyro_std, orient_std, mocap_std;
    double *s;               /* the state vector (SS_*), read and written */
    const double *z;         /* standard normals; the next is z[z_at] */
    int z_len, z_at;
    int src_index[4];        /* state index of theta, omega, x, y (-1: 0.0), when the phase is direct */
    void *observe;           /* else (x, F, p, c) -> observation, read at obs_index */
    int obs_index[4];
    double *pd_out;          /* the ticks' linear PD outputs (drop and rebound ticks) */
    int pd_len;
    double *hold_t, *hold_f; /* (record_holds) each tick's time and actuator forces */
    int hold_len, record_holds;
    int max_ticks, ticks;    /* ticks allowed in this call, ticks done */
} Controller;

static double gauss(Controller *C, double std) {
    if (!(C->noise && std > 0)) return 0.0;
    return 0.0 + std * C->z[C->z_at++];
}

static void push(double *h, int len, int depth, double v) {  /* deque(maxlen=depth).append on len entries */
    int i;
    if (len == depth) {
        for (i = 1; i < depth; i++) h[i - 1] = h[i];
        h[depth - 1] = v;
    } else {
        h[len] = v;
    }
}

/* One control tick at simulation time t (the phase time is t - law->t0) on the state y. */
static int tick(const Problem *P, Controller *C, double t, const double *y) {
    double *s = C->s, T = C->period, mech[4], gyro, cmd[2], pd, shaped, forces[MAXN];
    int i, len, lag, a;
    long long tk;
    if (C->observe) {
        double obs[MAXROWS];
        const double *arg[MAXARG];
        double *res[MAXARG];
        memset(arg, 0, sizeof(arg));
        memset(res, 0, sizeof(res));
        arg[0] = y; arg[1] = y + P->nx; arg[2] = P->p; arg[3] = P->c;  /* the actual forces (they are what the
                                                                            policy's state view reads) */
        res[0] = obs;
        ((sim_fun)C->observe)(arg, res, P->iw, P->w, 0);
        for (i = 0; i < 4; i++) mech[i] = obs[C->obs_index[i]];
    } else {
        for (i = 0; i < 4; i++) mech[i] = C->src_index[i] >= 0 ? y[C->src_index[i]] : 0.0;
    }
    s[SS_TICK] += 1.0;
    tk = (long long)s[SS_TICK];
    len = (int)s[SS_HIST];
    push(s + SS_THETA_H, len, C->depth, mech[0]);
    push(s + SS_X_H, len, C->depth, mech[2]);
    push(s + SS_Y_H, len, C->depth, mech[3]);
    gyro = mech[1] + gauss(C, C->gyro_std);
    push(s + SS_GYRO_H, len, C->depth, gyro);
    if (len < C->depth) len++;
    s[SS_HIST] = len;
    s[SS_OMEGA] = gyro;
    if (C->dead_reckoning) s[SS_THETA_EST] += T * gyro;
    if (tk % C->pitch_every == 0) {
        double reading;
        lag = C->pitch_latency < len - 1 ? C->pitch_latency : len - 1;
        reading = s[SS_THETA_H + len - 1 - lag] + gauss(C, C->orient_std);
        if (C->dead_reckoning && lag) {  /* T * sum(list(gyro_hist)[len - lag:]) */
            double acc = 0.0;
            for (i = len - lag; i < len; i++) acc += s[SS_GYRO_H + i];
            reading += T * acc;
        }
        s[SS_THETA_EST] = reading;
    }
    if (tk % C->mocap_every == 0) {
        double x_true, y_true, x_new;
        lag = C->mocap_latency < len - 1 ? C->mocap_latency : len - 1;
        x_true = s[SS_X_H + len - 1 - lag];
        y_true = s[SS_Y_H + len - 1 - lag];
        x_new = x_true + gauss(C, C->mocap_std);
        s[SS_VX] = (x_new - s[SS_X]) / ((double)C->mocap_every * T);
        s[SS_X] = x_new;
        s[SS_Y] = y_true + gauss(C, C->mocap_std);
    }
    law_u(C->law, t, s[SS_THETA_EST], s[SS_OMEGA], s[SS_X], s[SS_VX], cmd, &pd, &shaped);
    if (!C->stance) {  /* ControlEffort.add */
        double m = fabs(pd);
        s[SS_E_TICKS] += 1.0;
        s[SS_E_PD2] += pd * pd;
        if (m > s[SS_E_PDMAX]) s[SS_E_PDMAX] = m;
        s[SS_E_SH2] += shaped * shaped;
        C->pd_out[C->pd_len++] = pd;
    }
    if (C->delay == 0) {
        s[SS_HELD1] = cmd[0];
        s[SS_HELD2] = cmd[1];
    } else {  /* queue.append(cmd); held = queue.popleft() */
        double *q = s + SS_QUEUE;
        s[SS_HELD1] = q[0];
        s[SS_HELD2] = q[1];
        for (i = 0; i < 2 * (C->delay - 1); i++) q[i] = q[i + 2];
        q[2 * (C->delay - 1)] = cmd[0];
        q[2 * (C->delay - 1) + 1] = cmd[1];
    }
    if (!(isfinite(s[SS_HELD1]) && isfinite(s[SS_HELD2]))) return ERR_POLICY;
    command_map(C->law, s[SS_HELD1], s[SS_HELD2], forces);
    for (a = 0; a < P->nact; a++) C->held_on[a] = C->held_off[a] = forces[a];
    if (C->record_holds) {
        C->hold_t[C->hold_len] = t;
        for (a = 0; a < P->nact; a++) C->hold_f[(size_t)C->hold_len * P->nact + a] = forces[a];
        C->hold_len++;
    }
    C->ticks++;
    return 0;
}

/* integrate_phase's loop of sample intervals from t_start to t_limit, ticking the controller at every sample
 * instant: the segments' outputs one after the other in O (seg_points[i], seg_steps[i]: where segment i
 * starts), *n_seg segments. Returns OK_EVENT (O->event, t_event, y_event), OK_FINISHED (t_limit reached),
 * PAUSED (after a tick, at *t_out, y_out: max_ticks reached or the output nearly full; call again from
 * there), ERR_CAPACITY (the first segment does not fit), ERR_EDGE (an empty sample interval: Python goes on),
 * ERR_POLICY (a non-finite command) or sim_solve's errors. */
int sim_solve_sampled(const Problem *P, Controller *C, double t_start, double t_limit, const double *y0,
                      Output *O, int *seg_points, int *seg_steps, int *n_seg, double *t_out, double *y_out) {
    int n = P->n, points = 0, steps = 0, status, i;
    double t = t_start, y[MAXN];
    for (i = 0; i < n; i++) y[i] = y0[i];
    *n_seg = 0;
    C->ticks = 0;
    while (1) {
        double t_seg = (floor(t / C->period + 1e-9) + 1.0) * C->period;
        Output sub;
        if (!(t_seg < t_limit)) t_seg = t_limit;
        if (!(t_seg > t)) {
            *t_out = t;
            for (i = 0; i < n; i++) y_out[i] = y[i];
            return ERR_EDGE;
        }
        sub = *O;
        sub.capacity = O->capacity - points;  /* steps; the points (one more per segment) fit too */
        sub.ts = O->ts + points;
        sub.ys = O->ys + (size_t)points * n;
        sub.step_t0 = O->step_t0 + steps;
        sub.step_t1 = O->step_t1 + steps;
        sub.dense = O->dense + (size_t)steps * NPOW * n;
        if (sub.capacity < 1) status = ERR_CAPACITY;
        else status = sim_solve(P, t, t_seg, y, &sub);
        if (status == ERR_CAPACITY) {
            if (*n_seg == 0) return ERR_CAPACITY;
            *t_out = t;
            for (i = 0; i < n; i++) y_out[i] = y[i];
            return PAUSED;
        }
        O->t_fail = sub.t_fail;
        if (status < 0 && status != ERR_STEP) return status;
        seg_points[*n_seg] = points;
        seg_steps[*n_seg] = steps;
        (*n_seg)++;
        points += sub.n_points;
        steps += sub.n_steps;
        O->n_points = points;
        O->n_steps = steps;
        if (status == ERR_STEP) return ERR_STEP;
        if (status == OK_EVENT) {
            O->event = sub.event;
            O->t_event = sub.t_event;
            return OK_EVENT;
        }
        t = sub.ts[sub.n_points - 1];
        for (i = 0; i < n; i++) y[i] = sub.ys[(size_t)(sub.n_points - 1) * n + i];
        if (!(t_seg < t_limit)) return OK_FINISHED;
        status = tick(P, C, t, y);
        if (status < 0) {
            *t_out = t;
            for (i = 0; i < n; i++) y_out[i] = y[i];
            return status;
        }
        if (C->ticks >= C->max_ticks) {
            *t_out = t;
            for (i = 0; i < n; i++) y_out[i] = y[i];
            return PAUSED;
        }
    }
}
