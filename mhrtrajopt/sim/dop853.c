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
 * phase-time threshold) that Python computed from the policy itself.
 *
 * Compile with -ffp-contract=off (no fused multiply-adds), so the arithmetic
 * is the IEEE double arithmetic NumPy does.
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
enum { POL_CONSTANT = 0, POL_STATE_GE = 1, POL_TIME_LT = 2 };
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
} Problem;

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

static const double *command(const Problem *P, double t, const double *y) {
    if (P->pol_kind == POL_STATE_GE) return (y[P->pol_state] >= P->pol_threshold) ? P->cmd_on : P->cmd_off;
    if (P->pol_kind == POL_TIME_LT) return ((t - P->t0) < P->pol_threshold) ? P->cmd_on : P->cmd_off;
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
    double rows[MAXROWS], scales[MAXROWS];
    const double *cmd = command(P, t, y);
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
    double v, xdot[MAXN], rates[MAXN];
    int i, a, k;
    switch (P->ev_kind[e]) {
    case EV_GUARD: {
        const double *arg[MAXARG];
        double *res[MAXARG];
        memset(arg, 0, sizeof(arg));
        memset(res, 0, sizeof(res));
        F = y + P->nx;
        act = F;
        if (P->ev_forces[e]) act = P->lag ? F : command(P, t, y);
        arg[0] = y; arg[1] = act; arg[2] = P->p; arg[3] = P->c;
        res[0] = &v;
        ((sim_fun)P->guard[e])(arg, res, P->iw, P->w, 0);
        return v + P->ev_shift[e];
    }
    case EV_CHECK:
        if (!*have) {
            cmd = command(P, t, y);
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

/* common.norm: the RMS norm. */
static double rms(int n, const double *v) {
    double s = 0.0;
    int i;
    for (i = 0; i < n; i++) s += v[i] * v[i];
    return sqrt(s) / sqrt((double)n);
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
    d0 = rms(n, v);
    for (i = 0; i < n; i++) v[i] = f0[i] / scale[i];
    d1 = rms(n, v);
    if (d0 < 1e-5 || d1 < 1e-5) h0 = 1e-6;
    else h0 = 0.01 * d0 / d1;
    if (interval < h0) h0 = interval;
    for (i = 0; i < n; i++) y1[i] = y0[i] + (h0 * 1.0) * f0[i];
    rhs(P, t0 + h0 * 1.0, y1, f1);
    for (i = 0; i < n; i++) v[i] = (f1[i] - f0[i]) / scale[i];
    d2 = rms(n, v) / h0;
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

/* dy = (K[:s].T @ a[:s]) * h, then y + dy */
static void stage_point(int n, int s, double K[NSE][MAXN], const double *a, double h, const double *y,
                        double *out) {
    int i, j;
    for (i = 0; i < n; i++) {
        double acc = 0.0;
        for (j = 0; j < s; j++) acc += K[j][i] * a[j];
        out[i] = y[i] + acc * h;
    }
}

/* Integrate from t0 to t_bound (> t0) until the first event (all events are terminal). */
int sim_solve(const Problem *P, double t0, double t_bound, const double *y0, Output *O) {
    static const double MAX_FACTOR = 10, MIN_FACTOR = 0.2, SAFETY = 0.9;
    const double error_exponent = -1.0 / (7 + 1);
    const double EPS4 = 4 * 2.220446049250313e-16;
    int n = P->n, i, j, s, e;
    double K[NSE][MAXN];
    double y[MAXN], f[MAXN], y_new[MAXN], tmp[MAXN], scale[MAXN], g[MAXE], g_new[MAXE];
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
            for (i = 0; i < n; i++) K[0][i] = f[i];
            for (s = 1; s < NS; s++) {
                stage_point(n, s, K, A[s], h, y, tmp);
                rhs(P, t + C[s] * h, tmp, K[s]);
            }
            for (i = 0; i < n; i++) {
                double acc = 0.0;
                for (j = 0; j < NS; j++) acc += K[j][i] * B[j];
                y_new[i] = y[i] + h * acc;
            }
            rhs(P, t + h, y_new, K[NS]);
            /* the error norm */
            e5n = 0.0;
            e3n = 0.0;
            for (i = 0; i < n; i++) {
                double a5 = 0.0, a3 = 0.0;
                double ay = fabs(y[i]), ayn = fabs(y_new[i]);
                scale[i] = P->atol + (ay > ayn ? ay : ayn) * P->rtol;
                for (j = 0; j < NS + 1; j++) {
                    a5 += K[j][i] * E5[j];
                    a3 += K[j][i] * E3[j];
                }
                err5 = a5 / scale[i];
                err3 = a3 / scale[i];
                e5n += err5 * err5;
                e3n += err3 * err3;
            }
            e5n = sqrt(e5n);
            e5n = e5n * e5n;
            e3n = sqrt(e3n);
            e3n = e3n * e3n;
            if (e5n == 0 && e3n == 0) error_norm = 0.0;
            else error_norm = fabs(h) * e5n / sqrt((e5n + 0.01 * e3n) * n);
            if (error_norm < 1) {
                if (error_norm == 0) factor = MAX_FACTOR;
                else {
                    factor = SAFETY * pow(error_norm, error_exponent);
                    if (factor > MAX_FACTOR) factor = MAX_FACTOR;
                }
                if (rejected && factor > 1) factor = 1;
                h_abs *= factor;
                accepted = 1;
            } else {
                factor = SAFETY * pow(error_norm, error_exponent);
                if (factor < MIN_FACTOR) factor = MIN_FACTOR;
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
            stage_point(n, s, K, A[s], h, y_old, tmp);
            rhs(P, t_old + C[s] * h, tmp, K[s]);
        }
        Fd = O->dense + (size_t)O->n_steps * NPOW * n;
        for (i = 0; i < n; i++) {
            double dy = y_new[i] - y_old[i];
            Fd[i] = dy;
            Fd[n + i] = h * K[0][i] - dy;
            Fd[2 * n + i] = 2 * dy - h * (K[NS][i] + K[0][i]);
            for (s = 0; s < 4; s++) {
                double acc = 0.0;
                for (j = 0; j < NSE; j++) acc += D[s][j] * K[j][i];
                Fd[(3 + s) * n + i] = h * acc;
            }
        }
        O->step_t0[O->n_steps] = t_old;
        O->step_t1[O->n_steps] = t;
        O->n_steps++;
        for (i = 0; i < n; i++) {
            y[i] = y_new[i];
            f[i] = K[NS][i];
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

/* The right-hand side at one point (tests). */
void sim_rhs(const Problem *P, double t, const double *y, double *out) { rhs(P, t, y, out); }
