/* delta_opt: the dense evaluation of a path trajectory, compiled (see _dense.py).
 *
 * q, q', q'' (, q''') of a Cartesian path through the Delta IK, composed with a
 * piecewise-polynomial time law s(t), at many times: the same formulas, in the same
 * order of operations, as the numpy code of delta_opt.paths (Line, Arc,
 * QuinticBezierBlend, CompositePath), delta_opt.kinematics.numeric.ik_jet and
 * PathTrajectory._eval_upto.  Built without -ffast-math or contracted multiply-adds.
 *
 * Segment parameters (par, from offset spar[k]):
 *   line (0):   start[3], tangent[3]
 *   arc (1):    center[3], radius, u[3], v[3]
 *   bezier (2): length, n_table, a0[6*3], a1[5*3], a2[4*3], a3[3*3], speed2[9],
 *               uk[n+1], sk[n+1], sigk[n+1]
 * Geometry geo: L, l, d = r - R, singular threshold, U[3*3] (arms x xyz).
 * Returns 0, or -(1 + i) when sample i is out of reach or singular (the caller then
 * evaluates in numpy, which raises the error naming it).
 */
#include <math.h>

static double GL_W[12];
static double GL_X[12];

/* index of the last b[i] <= x in b[0..n-1] (numpy searchsorted side="right" minus 1),
   clipped to [0, hi] */
static long find(const double *b, long n, double x, long hi) {
    long lo = 0, up = n;
    while (lo < up) {
        long mid = (lo + up) / 2;
        if (b[mid] <= x) lo = mid + 1; else up = mid;
    }
    long k = lo - 1;
    if (k < 0) k = 0;
    if (k > hi) k = hi;
    return k;
}

/* find() started from the last answer *hint: the samples come in increasing order, so
   the answer is mostly the same piece or the next one (no branchy bisection) */
static long find_from(const double *b, long n, double x, long hi, long *hint) {
    long k = *hint;
    if (k >= 0 && k <= hi && b[k] <= x) {
        int steps = 0;
        while (k < hi && b[k + 1] <= x && steps < 8) {
            k++;
            steps++;
        }
        if (k == hi || b[k + 1] > x) {
            *hint = k;
            return k;
        }
    }
    k = find(b, n, x, hi);
    *hint = k;
    return k;
}

static double clip(double x, double lo, double hi) {
    /* numpy.clip: minimum(maximum(x, lo), hi) */
    double y = x > lo ? x : lo;
    return y < hi ? y : hi;
}

/* scipy PPoly evaluation of one piece: sum of c[deg - kp] * s^kp, lowest power first */
static double ppoly(const double *c, long rows, long npieces, long piece, double s) {
    double res = 0.0, z = 1.0;
    for (long kp = 0; kp < rows; kp++) {
        res = res + c[(rows - kp - 1) * npieces + piece] * z;
        if (kp < rows - 1) z *= s;
    }
    return res;
}

static double horner(const double *c, int rows, double u) {
    /* power basis, c[0] constant, highest last; out = out * u + c from c[rows-1] */
    double out = c[rows - 1];
    for (int i = rows - 2; i >= 0; i--) {
        out *= u;
        out += c[i];
    }
    return out;
}

static void horner3(const double *c, int rows, double u, double *out) {
    for (int d = 0; d < 3; d++) {
        double o = c[(rows - 1) * 3 + d];
        for (int i = rows - 2; i >= 0; i--) {
            o *= u;
            o += c[i * 3 + d];
        }
        out[d] = o;
    }
}

static double bz_speed(const double *sp2, double u) {
    double acc = horner(sp2, 9, u);
    if (acc < 0.0) acc = 0.0;
    return sqrt(acc);
}

static double bz_integrate(const double *sp2, double u0, double u1) {
    double half = 0.5 * (u1 - u0), mid = 0.5 * (u1 + u0), acc = 0.0;
    for (int i = 0; i < 12; i++) acc += bz_speed(sp2, mid + half * GL_X[i]) * GL_W[i];
    return half * acc;
}

static void bezier(const double *p, double s, int K, double *o, long *hint) {
    double length = p[0];
    long n = (long)p[1];
    const double *a0 = p + 2, *a1 = a0 + 18, *a2 = a1 + 15, *a3 = a2 + 12, *sp2 = a3 + 9;
    const double *uk = sp2 + 9, *sk = uk + n + 1, *sigk = sk + n + 1;
    long k = find_from(sk, n + 1, s, n - 1, hint);
    double u0 = uk[k], s0 = sk[k], du = uk[k + 1] - u0, ds = sk[k + 1] - s0;
    double t = (s - s0) / ds;
    double h00 = (1 + 2 * t) * ((1 - t) * (1 - t)), h10 = t * ((1 - t) * (1 - t));
    double h01 = t * t * (3 - 2 * t), h11 = t * t * (t - 1);
    double u = (h00 * u0 + h10 * ds / sigk[k] + h01 * (u0 + du) + h11 * ds / sigk[k + 1]);
    u = clip(u, u0, u0 + du);
    double tol = 1e-13 * (length > 1e-300 ? length : 1e-300);
    for (int it = 0; it < 30; it++) {
        double f = s0 + bz_integrate(sp2, u0, u) - s;
        if (fabs(f) < tol) break;
        u = clip(u - f / bz_speed(sp2, u), u0, u0 + du);
    }
    double pu[3], puu[3], puuu[3], p0[3];
    horner3(a0, 6, u, p0);
    horner3(a1, 5, u, pu);
    horner3(a2, 4, u, puu);
    horner3(a3, 3, u, puuu);
    double sig = sqrt(pu[0] * pu[0] + pu[1] * pu[1] + pu[2] * pu[2]);
    double sig_u = (pu[0] * puu[0] + pu[1] * puu[1] + pu[2] * puu[2]) / sig;
    double sig_uu = ((puu[0] * puu[0] + puu[1] * puu[1] + puu[2] * puu[2])
                     + (pu[0] * puuu[0] + pu[1] * puuu[1] + pu[2] * puuu[2])
                     - sig_u * sig_u) / sig;
    double u1 = 1.0 / sig;
    double u2 = -sig_u / pow(sig, 3);
    double u3 = -sig_uu / pow(sig, 4) + 3.0 * (sig_u * sig_u) / pow(sig, 5);
    for (int d = 0; d < 3; d++) {
        o[d] = p0[d];
        o[3 + d] = pu[d] * u1;
        if (K >= 2) o[6 + d] = puu[d] * (u1 * u1) + pu[d] * u2;
        if (K >= 3) o[9 + d] = puuu[d] * pow(u1, 3) + 3.0 * puu[d] * u1 * u2 + pu[d] * u3;
    }
}

static void segment(int type, const double *p, double s, int K, double *o, long *hint) {
    if (type == 0) {
        for (int d = 0; d < 3; d++) {
            o[d] = s * p[3 + d] + p[d];
            o[3 + d] = p[3 + d];
            o[6 + d] = 0.0;
            o[9 + d] = 0.0;
        }
    } else if (type == 1) {
        double R = p[3], phi = s / R, c = cos(phi), sn = sin(phi);
        for (int d = 0; d < 3; d++) {
            double rad = c * p[4 + d] + sn * p[7 + d];
            double tan_ = c * p[7 + d] - sn * p[4 + d];
            o[d] = p[d] + R * rad;
            o[3 + d] = tan_;
            o[6 + d] = rad * (-1.0 / R);
            o[9 + d] = tan_ * (-1.0 / (R * R));
        }
    } else {
        bezier(p, s, K, o, hint);
    }
}

/* Delta IK jet of one point: P (K+1 rows of xyz), Q (K+1 rows of 3 joints).  With sc,
 * the angle's (sin, cos) of each joint up to a positive factor go to sc[2i], sc[2i+1]
 * and Q[i] = atan2(sc[2i], sc[2i+1]) is left to the caller. */
static int ik_jet(const double *geo, const double *P, int K, double *Q, double *sc) {
    double L2 = 2.0 * geo[0], Lsq = geo[0] * geo[0], lsq = geo[1] * geo[1], d = geo[2];
    double stol = geo[3];
    const double *U = geo + 4;
    const double *p0 = P, *p1 = P + 3, *p2 = P + 6, *p3 = P + 9;
    double pp00 = p0[0] * p0[0] + p0[1] * p0[1] + p0[2] * p0[2];
    double pp01 = p0[0] * p1[0] + p0[1] * p1[1] + p0[2] * p1[2];
    double pp11 = 0, pp02 = 0, pp12 = 0, pp03 = 0;
    if (K >= 2) {
        pp11 = p1[0] * p1[0] + p1[1] * p1[1] + p1[2] * p1[2];
        pp02 = p0[0] * p2[0] + p0[1] * p2[1] + p0[2] * p2[2];
    }
    if (K >= 3) {
        pp12 = p1[0] * p2[0] + p1[1] * p2[1] + p1[2] * p2[2];
        pp03 = p0[0] * p3[0] + p0[1] * p3[1] + p0[2] * p3[2];
    }
    for (int i = 0; i < 3; i++) {
        const double *u = U + 3 * i;
        double x0 = u[0] * p0[0] + u[1] * p0[1] + u[2] * p0[2] + d;
        double x1 = u[0] * p1[0] + u[1] * p1[1] + u[2] * p1[2];
        double z0 = p0[2], z1 = p1[2];
        double c = -(pp00 + (Lsq - lsq - d * d) + 2.0 * d * x0);
        double a = -L2 * x0, b = L2 * z0;
        double rho2 = a * a + b * b;
        double s2 = rho2 - c * c;
        if (!(s2 >= 0.0)) return 1;
        double s = sqrt(s2);
        double cn = a * c - b * s, sn = b * c + a * s;
        double f = L2 / rho2;
        double LC = cn * f, LS = sn * f;
        if (s < stol) return 1;
        double iD = 1.0 / s;
        double c1 = -2.0 * (pp01 + d * x1);
        double H1 = z1 * LS - x1 * LC;
        double t1 = (H1 - c1) * iD;
        if (sc) {
            sc[2 * i] = sn;
            sc[2 * i + 1] = cn;
        } else {
            Q[i] = atan2(sn, cn);
        }
        Q[3 + i] = t1;
        if (K >= 2) {
            double x2 = u[0] * p2[0] + u[1] * p2[1] + u[2] * p2[2], z2 = p2[2];
            double c2 = -2.0 * (pp11 + pp02 + d * x2);
            double H2 = z2 * LS - x2 * LC;
            double K1 = z1 * LC + x1 * LS;
            double t1sq = t1 * t1;
            double t2 = (H2 - c2 + 2.0 * t1 * K1 - t1sq * c) * iD;
            Q[6 + i] = t2;
            if (K >= 3) {
                double x3 = u[0] * p3[0] + u[1] * p3[1] + u[2] * p3[2], z3 = p3[2];
                double c3 = -2.0 * (3.0 * pp12 + pp03 + d * x3);
                double H3 = z3 * LS - x3 * LC;
                double K2 = z2 * LC + x2 * LS;
                double t3 = (H3 - c3 + 3.0 * (t1 * K2 + t2 * K1 - t1sq * H1 - t1 * t2 * c)
                             + t1sq * t1 * s) * iD;
                Q[9 + i] = t3;
            }
        }
    }
    return 0;
}

/* One trajectory: the time law, the path and the robot (the arguments of dense_eval). */
typedef struct {
    long nb;
    const double *tb;
    const double *lc[4];
    const long *lr;
    const double *slo, *shi;
    int carry;
    double plen;
    long nseg;
    const double *off, *slen;
    const long *stype, *spar;
    const double *par, *geo;
    int orders;
} Traj;

/* q and its first `orders` time derivatives at time ti: e[k][joint]; the hints are the
 * law piece, the path segment and the blend's table entry of the previous sample.
 * With pos (9 values), the position is not computed: pos gets each joint's (sin, cos)
 * of ik_jet and its carry term, e[0][q] = atan2(pos[2q], pos[2q+1]) + pos[6 + q].
 * Returns 1 where the point is out of reach or singular. */
static int sample(const Traj *T, double ti, long *hj, long *hk, long *hb, double e[4][3],
                  double *pos) {
    long npc = T->nb - 1;
    int orders = T->orders;
    long j = find_from(T->tb, T->nb, ti, npc - 1, hj);
    double tau = ti - T->tb[j];
    double s_law = ppoly(T->lc[0], T->lr[0], npc, j, tau);
    double sd = ppoly(T->lc[1], T->lr[1], npc, j, tau);
    double sdd = orders >= 2 ? ppoly(T->lc[2], T->lr[2], npc, j, tau) : 0.0;
    double sddd = orders >= 3 ? ppoly(T->lc[3], T->lr[3], npc, j, tau) : 0.0;
    double s = clip(s_law, T->slo[j], T->shi[j]);
    long k = find_from(T->off, T->nseg + 1, s, T->nseg - 1, hk);
    double us = clip(s - T->off[k], 0.0, T->slen[k]);
    double P[12], Q[12];
    segment((int)T->stype[k], T->par + T->spar[k], us, orders, P, hb);
    if (ik_jet(T->geo, P, orders, Q, pos)) return 1;
    double ds = T->carry ? clip(s_law, 0.0, T->plen) - s : 0.0;
    for (int q = 0; q < 3; q++) {
        if (pos) pos[6 + q] = T->carry ? Q[3 + q] * ds : 0.0;
        else e[0][q] = T->carry ? Q[q] + Q[3 + q] * ds : Q[q];
        e[1][q] = Q[3 + q] * sd;
    }
    if (orders >= 2)
        for (int q = 0; q < 3; q++) e[2][q] = Q[6 + q] * (sd * sd) + Q[3 + q] * sdd;
    if (orders >= 3)
        for (int q = 0; q < 3; q++)
            e[3][q] = Q[9 + q] * pow(sd, 3) + 3.0 * Q[6 + q] * sd * sdd + Q[3 + q] * sddd;
    return 0;
}

#define TRAJ_ARGS long nb, const double *tb, \
    const double *lc0, const double *lc1, const double *lc2, const double *lc3, \
    const long *lr, const double *slo, const double *shi, int carry, \
    double plen, long nseg, const double *off, const double *slen, const long *stype, \
    const long *spar, const double *par, const double *geo, int orders
#define TRAJ_INIT {nb, tb, {lc0, lc1, lc2, lc3}, lr, slo, shi, carry, plen, nseg, off, slen, \
    stype, spar, par, geo, orders}

/* E[k, i, :] (k = 0..orders) at the times t[0..n-1].
 * law: nb breaks tb; lc[k] = coefficients of the k-th derivative's PPoly (lr[k] rows,
 *      nb - 1 columns), k = 0..3.
 * slo, shi: the path parameter of law piece j is clipped to [slo[j], shi[j]];
 * carry: the position is carried back to clip(s(t), 0, plen) to first order.
 * path: nseg segments from offsets off[0..nseg], lengths slen, types stype, parameters
 *       par + spar[k]. */
long dense_eval(long n, const double *t, TRAJ_ARGS, double *E) {
    const Traj T = TRAJ_INIT;
    long hj = 0, hk = 0, hb = 0;
    double e[4][3];
    for (long i = 0; i < n; i++) {
        if (sample(&T, t[i], &hj, &hk, &hb, e, 0)) return -(1 + i);
        for (int k = 0; k <= orders; k++)
            for (int q = 0; q < 3; q++) E[3 * (k * n + i) + q] = e[k][q];
    }
    return 0;
}

/* A monotone stand-in for atan2(y, x) on (-pi, pi], in (-2, 2] (the "diamond angle"):
 * its slope is 1/2 to 1 per radian, and -0 is treated as atan2 treats it. */
static double pseudo_angle(double y, double x) {
    double ay = fabs(y), r = ay / (fabs(x) + ay);
    double p = x >= 0.0 ? r : 2.0 - r;
    return signbit(y) ? -p : p;
}

/* The peaks of dense_eval's E without storing it: for k = 0..orders and each joint the
 * largest and smallest value, hi[3k + q] and lo[3k + q], and the first sample index where
 * each is reached, ihi and ilo (numpy's argmax / argmin).  nonfinite[k] counts the
 * samples of order k with a NaN or infinite value (the peaks then skip them).  Returns
 * what dense_eval returns.
 *
 * The position's atan2 is most of a sample's cost and only its peaks are wanted: it is
 * evaluated only where the sample can reach one.  Each joint's pseudo_angle of the
 * sample, monotone in the angle with slope at most 1, is compared with the largest and
 * smallest seen so far (pa_hi, pa_lo); the sample that reaches the position's maximum
 * has a pseudo angle at least pa_hi - 2C - (round-off), C the largest carry term so far
 * (|q'| ds of the one-sided TOPP-RA law, below 1e-9 rad), so every sample within
 * margin = 1e-9 + 2C of pa_hi is evaluated, and the others cannot be the maximum (nor
 * tie with it): hi, lo, ihi and ilo are those of evaluating every sample. */
long dense_reduce(long n, const double *t, TRAJ_ARGS, double *hi, double *lo, long *ihi,
                  long *ilo, long *nonfinite) {
    const Traj T = TRAJ_INIT;
    long hj = 0, hk = 0, hb = 0;
    double e[4][3], pos[9];
    double pa_hi[3], pa_lo[3], carry_max = 0.0;
    for (int k = 0; k <= orders; k++) {
        nonfinite[k] = 0;
        for (int q = 0; q < 3; q++) {
            hi[3 * k + q] = -INFINITY;
            lo[3 * k + q] = INFINITY;
            ihi[3 * k + q] = ilo[3 * k + q] = 0;
        }
    }
    for (int q = 0; q < 3; q++) {
        pa_hi[q] = -INFINITY;
        pa_lo[q] = INFINITY;
    }
    for (long i = 0; i < n; i++) {
        if (sample(&T, t[i], &hj, &hk, &hb, e, pos)) return -(1 + i);
        for (int q = 0; q < 3; q++) {
            double c = fabs(pos[6 + q]);
            if (c > carry_max || !isfinite(c)) carry_max = isfinite(c) ? c : INFINITY;
        }
        double margin = 1e-9 + 2.0 * carry_max;
        for (int q = 0; q < 3; q++) {
            double pa = pseudo_angle(pos[2 * q], pos[2 * q + 1]);
            int cand = !(pa < pa_hi[q] - margin && pa > pa_lo[q] + margin);
            if (pa > pa_hi[q] || !isfinite(pa)) pa_hi[q] = isfinite(pa) ? pa : INFINITY;
            if (pa < pa_lo[q] || !isfinite(pa)) pa_lo[q] = isfinite(pa) ? pa : -INFINITY;
            if (cand) {
                double v = atan2(pos[2 * q], pos[2 * q + 1]);
                e[0][q] = T.carry ? v + pos[6 + q] : v;
            } else {
                e[0][q] = 0.5 * (hi[q] + lo[q]);    /* inside the peaks: no update */
            }
        }
        for (int k = 0; k <= orders; k++)
            for (int q = 0; q < 3; q++) {
                double v = e[k][q];
                long c = 3 * k + q;
                if (!isfinite(v)) {
                    nonfinite[k]++;
                    continue;
                }
                if (v > hi[c]) {
                    hi[c] = v;
                    ihi[c] = i;
                }
                if (v < lo[c]) {
                    lo[c] = v;
                    ilo[c] = i;
                }
            }
    }
    return 0;
}

void set_gauss(const double *x, const double *w) {
    for (int i = 0; i < 12; i++) {
        GL_X[i] = x[i];
        GL_W[i] = w[i];
    }
}
