/* Native kernels of the MPC (validate/controllers/native.py): the iLQR backward pass and the closed-loop rollout.
 *
 * 1. The iLQR backward pass of validate/controllers/ilqr_solver.py, in C.
 *
 * The same recursion, the same box-DDP active set and the same arithmetic as the NumPy
 * reference (_backward_pass there); only the order of the floating-point sums differs (BLAS vs
 * these loops), so the results agree to rounding. NumPy spends ~1 us per small-matrix call and
 * a step needs ~25 of them; here a step of the planar hopper (nx = 10, nu = 2) is a few
 * thousand flops.
 *
 * Arrays are C-contiguous doubles: A (T, nx, nx), B (T, nx, nu), X (T+1, nx), U (T, nu),
 * Xr (>= T, nx), Ur (T, nu), Qk (T, nx, nx), R (nu, nu), Qf (nx, nx), xT (nx), lo, hi (nu).
 * Outputs d (T, nu), G (T, nu, nx), dec[2] = (linear, quadratic) expected decrease.
 * work: backward_pass_work_size(nx, nu) doubles.
 * Returns 0, 1 when a Q_uu (restricted to the free controls) is not positive definite, or 2
 * when nu > MAX_NU.
 */
#include <math.h>
#include <string.h>

#define MAX_NU 16

/* The scratch space of backward_pass, in doubles (the layout at its start). */
int backward_pass_work_size(int nx, int nu) {
    return 4 * nx * nx + 2 * nx * nu + 2 * nu * nu + nu * (nx + 1) + 3 * nx + 3 * nu;
}

/* Cholesky in place of the n x n SPD matrix a (row-major, lower triangle): 0 or 1 if not PD. */
static int cholesky(double *a, int n) {
    for (int j = 0; j < n; ++j) {
        double s = a[j * n + j];
        for (int k = 0; k < j; ++k) s -= a[j * n + k] * a[j * n + k];
        if (!(s > 0.0)) return 1; /* also NaN */
        double l = sqrt(s);
        a[j * n + j] = l;
        for (int i = j + 1; i < n; ++i) {
            double t = a[i * n + j];
            for (int k = 0; k < j; ++k) t -= a[i * n + k] * a[j * n + k];
            a[i * n + j] = t / l;
        }
    }
    return 0;
}

/* Solve L L^T x = b for m right-hand sides b (n x m, row-major), in place. */
static void chol_solve(const double *L, int n, double *b, int m) {
    for (int c = 0; c < m; ++c) {
        for (int i = 0; i < n; ++i) {
            double t = b[i * m + c];
            for (int k = 0; k < i; ++k) t -= L[i * n + k] * b[k * m + c];
            b[i * m + c] = t / L[i * n + i];
        }
        for (int i = n - 1; i >= 0; --i) {
            double t = b[i * m + c];
            for (int k = i + 1; k < n; ++k) t -= L[k * n + i] * b[k * m + c];
            b[i * m + c] = t / L[i * n + i];
        }
    }
}

int backward_pass(int T, int nx, int nu,
                  const double *A, const double *B, const double *X, const double *U,
                  const double *Xr, const double *Ur, const double *Qk, const double *R,
                  const double *Qf, const double *xT, double mu, const double *lo, const double *hi,
                  double *d, double *G, double *dec, double *work) {
    if (nu > MAX_NU) return 2;
    double *Vxx = work;               /* nx nx */
    double *VA = Vxx + nx * nx;       /* nx nx: Vxx A */
    double *Qxx = VA + nx * nx;       /* nx nx */
    double *Vn = Qxx + nx * nx;       /* nx nx: next Vxx */
    double *VB = Vn + nx * nx;        /* nx nu: Vxx B */
    double *Qux = VB + nx * nu;       /* nu nx */
    double *Quu = Qux + nu * nx;      /* nu nu */
    double *H = Quu + nu * nu;        /* nu nu: factorised */
    double *rhs = H + nu * nu;        /* nu (nx + 1) */
    double *Vx = rhs + nu * (nx + 1); /* nx */
    double *Qx = Vx + nx;             /* nx */
    double *ex = Qx + nx;             /* nx */
    double *Qu = ex + nx;             /* nu */
    double *eu = Qu + nu;             /* nu */
    double *QuuD = eu + nu;           /* nu: Quu d */
    int freeidx[MAX_NU];
    double lin_dec = 0.0, quad_dec = 0.0;

    /* Vx = Qf (x_T - xT), Vxx = Qf */
    for (int i = 0; i < nx; ++i) ex[i] = X[T * nx + i] - xT[i];
    for (int i = 0; i < nx; ++i) {
        double s = 0.0;
        for (int j = 0; j < nx; ++j) s += Qf[i * nx + j] * ex[j];
        Vx[i] = s;
    }
    memcpy(Vxx, Qf, sizeof(double) * nx * nx);
    memset(d, 0, sizeof(double) * T * nu);
    memset(G, 0, sizeof(double) * T * nu * nx);

    for (int k = T - 1; k >= 0; --k) {
        const double *Ak = A + (size_t)k * nx * nx, *Bk = B + (size_t)k * nx * nu;
        const double *Q = Qk + (size_t)k * nx * nx;
        const double *xk = X + (size_t)k * nx, *uk = U + (size_t)k * nu;
        double *dk = d + (size_t)k * nu, *Gk = G + (size_t)k * nu * nx;
        for (int i = 0; i < nx; ++i) ex[i] = xk[i] - Xr[(size_t)k * nx + i];
        for (int i = 0; i < nu; ++i) eu[i] = uk[i] - Ur[(size_t)k * nu + i];
        /* Qx = Q ex + A^T Vx;  Qu = R eu + B^T Vx */
        for (int i = 0; i < nx; ++i) {
            double s = 0.0;
            for (int j = 0; j < nx; ++j) s += Q[i * nx + j] * ex[j] + Ak[j * nx + i] * Vx[j];
            Qx[i] = s;
        }
        for (int i = 0; i < nu; ++i) {
            double s = 0.0;
            for (int j = 0; j < nu; ++j) s += R[i * nu + j] * eu[j];
            for (int j = 0; j < nx; ++j) s += Bk[j * nu + i] * Vx[j];
            Qu[i] = s;
        }
        /* VA = Vxx A, VB = Vxx B */
        for (int i = 0; i < nx; ++i) {
            const double *vrow = Vxx + i * nx;
            double *varow = VA + i * nx, *vbrow = VB + i * nu;
            for (int j = 0; j < nx; ++j) varow[j] = 0.0;
            for (int j = 0; j < nu; ++j) vbrow[j] = 0.0;
            for (int l = 0; l < nx; ++l) {
                double v = vrow[l];
                const double *arow = Ak + l * nx, *brow = Bk + l * nu;
                for (int j = 0; j < nx; ++j) varow[j] += v * arow[j];
                for (int j = 0; j < nu; ++j) vbrow[j] += v * brow[j];
            }
        }
        /* Qxx = Q + A^T VA;  Quu = R + B^T VB;  Qux = VB^T A */
        for (int i = 0; i < nx * nx; ++i) Qxx[i] = Q[i];
        for (int l = 0; l < nx; ++l) {
            const double *arow = Ak + l * nx, *varow = VA + l * nx;
            for (int i = 0; i < nx; ++i) {
                double a = arow[i];
                double *qrow = Qxx + i * nx;
                for (int j = 0; j < nx; ++j) qrow[j] += a * varow[j];
            }
        }
        for (int i = 0; i < nu; ++i)
            for (int j = 0; j < nu; ++j) {
                double s = R[i * nu + j];
                for (int l = 0; l < nx; ++l) s += Bk[l * nu + i] * VB[l * nu + j];
                Quu[i * nu + j] = s;
            }
        for (int i = 0; i < nu * nx; ++i) Qux[i] = 0.0;
        for (int l = 0; l < nx; ++l) {
            const double *arow = Ak + l * nx, *vbrow = VB + l * nu;
            for (int i = 0; i < nu; ++i) {
                double v = vbrow[i];
                double *qrow = Qux + i * nx;
                for (int j = 0; j < nx; ++j) qrow[j] += v * arow[j];
            }
        }
        /* the free controls: all, or (box-DDP's active set on the nominal) those not at a
         * bound that the unconstrained step -Qu would push further out */
        int nf = 0;
        for (int i = 0; i < nu; ++i) {
            int at_hi = uk[i] >= hi[i] - 1e-9, at_lo = uk[i] <= lo[i] + 1e-9;
            double step = -Qu[i];
            int clamped = (at_hi && step > 0) || (at_lo && step < 0);
            if (!clamped) freeidx[nf++] = i;
        }
        if (nf > 0) {
            for (int a = 0; a < nf; ++a) {
                for (int b = 0; b < nf; ++b) H[a * nf + b] = Quu[freeidx[a] * nu + freeidx[b]];
                H[a * nf + a] += mu;
            }
            if (cholesky(H, nf)) return 1;
            int m = nx + 1;
            for (int a = 0; a < nf; ++a) {
                rhs[a * m] = Qu[freeidx[a]];
                for (int j = 0; j < nx; ++j) rhs[a * m + 1 + j] = Qux[freeidx[a] * nx + j];
            }
            chol_solve(H, nf, rhs, m);
            for (int a = 0; a < nf; ++a) {
                int i = freeidx[a];
                dk[i] = -rhs[a * m];
                for (int j = 0; j < nx; ++j) Gk[i * nx + j] = -rhs[a * m + 1 + j];
            }
        }
        /* expected decrease; Vx = Qx + G^T Quu d + G^T Qu + Qux^T d */
        for (int i = 0; i < nu; ++i) {
            double s = 0.0;
            for (int j = 0; j < nu; ++j) s += Quu[i * nu + j] * dk[j];
            QuuD[i] = s;
        }
        double l1 = 0.0, l2 = 0.0;
        for (int i = 0; i < nu; ++i) {
            l1 += dk[i] * Qu[i];
            l2 += dk[i] * QuuD[i];
        }
        lin_dec += l1;
        quad_dec += 0.5 * l2;
        for (int j = 0; j < nx; ++j) {
            double s = Qx[j];
            for (int i = 0; i < nu; ++i)
                s += Gk[i * nx + j] * (QuuD[i] + Qu[i]) + Qux[i * nx + j] * dk[i];
            Vx[j] = s;
        }
        /* Vxx = Qxx + G^T Quu G + G^T Qux + Qux^T G, symmetrised.
         * W = Quu G + Qux (nu x nx) gives G^T W + Qux^T G. */
        for (int i = 0; i < nu; ++i)
            for (int j = 0; j < nx; ++j) {
                double s = Qux[i * nx + j];
                for (int l = 0; l < nu; ++l) s += Quu[i * nu + l] * Gk[l * nx + j];
                rhs[i * nx + j] = s; /* W, reusing rhs */
            }
        for (int r = 0; r < nx; ++r) {
            for (int c = 0; c < nx; ++c) {
                double s = Qxx[r * nx + c];
                for (int i = 0; i < nu; ++i) s += Gk[i * nx + r] * rhs[i * nx + c] + Qux[i * nx + r] * Gk[i * nx + c];
                Vn[r * nx + c] = s;
            }
        }
        for (int r = 0; r < nx; ++r)
            for (int c = 0; c < nx; ++c) Vxx[r * nx + c] = 0.5 * (Vn[r * nx + c] + Vn[c * nx + r]);
    }
    dec[0] = lin_dec;
    dec[1] = quad_dec;
    return 0;
}

/* The stage cost of one step for a rollout's early stop: ½ (x − x̄)ᵀ Q (x − x̄) + ½ (ū − ū_ref)ᵀ R (ū − ū_ref),
 * with ū the control clipped to [lo, hi] (as the caller clips U before it prices a run). The
 * bound's arrays: Xr (T, nx), Ur (T, nu), Qk (T, nx, nx), R (nu, nu), lo, hi (nu). */
typedef struct {
    const double *Xr, *Ur, *Qk, *R, *lo, *hi;
    double bound;
} stage_bound;

#define MAX_NX 64 /* the bound's state size limit (native.py checks it) */
static double stage_term(const stage_bound *b, int nx, int nu, int k, const double *xk, const double *uk) {
    double ex[MAX_NX], eu[MAX_NU], q = 0.0, r = 0.0;
    const double *xr = b->Xr + (size_t)k * nx, *ur = b->Ur + (size_t)k * nu, *Q = b->Qk + (size_t)k * nx * nx;
    for (int i = 0; i < nx; ++i) ex[i] = xk[i] - xr[i];
    for (int i = 0; i < nu; ++i) {
        double u = uk[i] < b->lo[i] ? b->lo[i] : (uk[i] > b->hi[i] ? b->hi[i] : uk[i]);
        eu[i] = u - ur[i];
    }
    for (int i = 0; i < nx; ++i) {
        double s = 0.0;
        for (int j = 0; j < nx; ++j) s += Q[i * nx + j] * ex[j];
        q += ex[i] * s;
    }
    for (int i = 0; i < nu; ++i) {
        double s = 0.0;
        for (int j = 0; j < nu; ++j) s += b->R[i * nu + j] * eu[j];
        r += eu[i] * s;
    }
    return 0.5 * (q + r);
}

/* u_k = c_k + G_k x_k into uk and ctrl: G_k x_k first, then + c_k (the NumPy loop's order). */
static void feedback(int nx, int nu, int k, const double *c, const double *G, const double *xk, double *uk,
                     double *ctrl) {
    const double *Gk = G + (size_t)k * nu * nx;
    for (int i = 0; i < nu; ++i) {
        double s = 0.0;
        for (int j = 0; j < nx; ++j) s += Gk[i * nx + j] * xk[j];
        s = c[(size_t)k * nu + i] + s;
        uk[i] = s;
        ctrl[i] = s;
    }
}

/* A linearisation point as validate/sim.py Linearizer._set writes it into an MjData's arrays:
 * state x (nq + nv) and controls u set, the solver warm start and the applied forces zeroed
 * (the data's time is left alone: no force here depends on it). */
static void set_point(double *qpos, double *qvel, double *ctrl, double *warm, double *xfrc, double *qfrc, int nq,
                      int nv, int nu, int nbody, const double *x, const double *u) {
    memcpy(qpos, x, sizeof(double) * nq);
    memcpy(qvel, x + nq, sizeof(double) * nv);
    memcpy(ctrl, u, sizeof(double) * nu);
    memset(warm, 0, sizeof(double) * nv);
    memset(xfrc, 0, sizeof(double) * 6 * nbody);
    memset(qfrc, 0, sizeof(double) * nv);
}

/* The closed-loop rollout of validate/controllers/dynamics.py (DirectDynamics.rollout) on a
 * MuJoCo-contact variant: u_k = c_k + G_k x_k, then one mj_step, x_{k+1} = (qpos, qvel).
 * mj_step is MuJoCo's own, called through the pointer `step` (libmujoco, already loaded by the
 * bindings), on the model and data of the caller's MjModel / MjData; qpos, qvel and ctrl are
 * that MjData's arrays. c (T, nu), G (T, nu, nx), X (T+1, nx) with X[0] set, U (T, nu);
 * nx = nq + nv. MuJoCo clamps ctrl to ctrlrange itself; the caller clips U and checks
 * warnings and finiteness afterwards. With a bound (`b` not NULL) the run stops before step k
 * once the stage cost of steps 0 … k exceeds b->bound: a line-search candidate that cannot be
 * accepted (the stage costs are non-negative). Returns the number of steps simulated (T: all). */
typedef void (*mj_step_fn)(const void *m, void *d);

int rollout(mj_step_fn step, const void *m, void *d, double *qpos, double *qvel, double *ctrl,
            int nq, int nv, int nu, int T, const double *c, const double *G, double *X, double *U,
            const stage_bound *b) {
    int nx = nq + nv;
    double partial = 0.0;
    for (int k = 0; k < T; ++k) {
        const double *xk = X + (size_t)k * nx;
        double *uk = U + (size_t)k * nu;
        feedback(nx, nu, k, c, G, xk, uk, ctrl);
        if (b) {
            partial += stage_term(b, nx, nu, k, xk, uk);
            if (partial > b->bound) return k;
        }
        step(m, d);
        double *xn = X + (size_t)(k + 1) * nx;
        memcpy(xn, qpos, sizeof(double) * nq);
        memcpy(xn + nq, qvel, sizeof(double) * nv);
    }
    return T;
}

/* 3. The external-force ground variants (envs/contact_variants.py: `smooth`, `spring_damper`)
 * on the flat floor, in C: their force law (_ExternalGround.apply, SmoothContact.apply), the
 * env step built on it (`substeps` x mj_step1 / law / mj_step2, as env.step and
 * DirectDynamics.rollout do), the closed-loop rollout over those steps, and the
 * finite-difference linearisation of one env step (validate/sim.py Linearizer, own-FD branch:
 * the same perturbations, the same one-sided rule at control limits, the same divisions).
 * The arithmetic is the Python code's, operation for operation, so the results agree with it to
 * rounding (tests/test_validate.py). mj_step1, mj_step2 and mj_objectVelocity are MuJoCo's own,
 * called through pointers into the libmujoco that the bindings loaded. */
#define MAX_FEET 8
#define MAX_STOPS 4
#define OBJ_SITE 6 /* mjOBJ_SITE */

typedef void (*mj_objvel_fn)(const void *m, const void *d, int objtype, int objid, double *res, int flg_local);

/* One MjData as the laws see it: its address and the arrays they read and write. */
typedef struct {
    void *d;
    double *qpos, *qvel, *ctrl, *warm, *site_xpos, *xipos, *xfrc, *qfrc, *qacc;
} ext_data;

typedef struct {
    mj_step_fn step1, step2, fwd_velocity;
    mj_objvel_fn objvel;
    const void *m;
    ext_data data, aux; /* aux: the linearisation's second MjData (see ext_linearize) */
    int nq, nv, nu, substeps, nfeet, law, nstops; /* law: 0 smooth, 1 spring_damper */
    int site[MAX_FEET], body[MAX_FEET];
    double radius[MAX_FEET], mu[MAX_FEET];
    /* smooth: f0 N, kappa N/m, upsilon_hat m/s, dissipation s/m, its smoothing delta;
     * spring_damper: k N/m, b N s/m */
    double f0, kappa, upsilon_hat, dissipation, smoothing, k, b;
    int stop_qadr[MAX_STOPS], stop_dadr[MAX_STOPS];
    double stop[MAX_STOPS][5]; /* r_min, r_max (m), k_stop N/m, b_stop N s/m, kappa_s 1/m */
    mj_step_fn forward; /* mj_forward: the linearisation's warm start (ext_warm) */
    int nbody;
} ext_model;

int ext_model_size(void) { return (int)sizeof(ext_model); }

static double dissipation_h(double y, double delta) { return 0.5 * (y + sqrt(y * y + delta * delta)); }

/* The ground force on each foot (world frame, at the site, plus its torque about the body's
 * CoM) into xfrc_applied, and the smooth stops into qfrc_applied, from D's kinematics. */
static void ext_apply(const ext_model *e, const ext_data *D) {
    double vel[6];
    for (int i = 0; i < e->nfeet; ++i) {
        int s = e->site[i], b = e->body[i];
        double px = D->site_xpos[3 * s], py = D->site_xpos[3 * s + 1], pz = D->site_xpos[3 * s + 2];
        e->objvel(e->m, D->d, OBJ_SITE, s, vel, 0);
        double vx = vel[3], vy = vel[4], vz = vel[5], phi = pz - e->radius[i];
        double fx, fy, fz;
        if (e->law == 0) { /* softplus normal force x Hunt-Crossley factor, tanh friction */
            double a = -e->kappa * phi / e->f0;
            double ln = e->f0 * ((a > 0.0 ? a : 0.0) + log2(1.0 + exp2(-fabs(a))));
            if (e->dissipation != 0.0)
                ln *= dissipation_h(1.0 - e->dissipation * vz, e->smoothing) / dissipation_h(1.0, e->smoothing);
            double k = -e->mu[i] * ln, uh = e->upsilon_hat;
            fx = k * tanh(vx / uh);
            fy = k * tanh(vy / uh);
            fz = ln;
        } else if (phi >= 0.0) {
            fx = fy = fz = 0.0;
        } else {
            fx = -e->b * vx;
            fy = -e->b * vy;
            fz = -e->k * phi - e->b * vz;
        }
        double ax = px - D->xipos[3 * b], ay = py - D->xipos[3 * b + 1], az = pz - D->xipos[3 * b + 2];
        double *w = D->xfrc + 6 * b;
        w[0] = fx;
        w[1] = fy;
        w[2] = fz;
        w[3] = ay * fz - az * fy;
        w[4] = az * fx - ax * fz;
        w[5] = ax * fy - ay * fx;
    }
    for (int n = 0; n < e->nstops; ++n) { /* smooth_stop_force */
        const double *p = e->stop[n];
        double r = D->qpos[e->stop_qadr[n]], rdot = D->qvel[e->stop_dadr[n]];
        double d_hi = r - p[1], d_lo = r - p[0];
        double s_hi = 0.5 * (1.0 + tanh(p[4] * d_hi)), s_lo = 0.5 * (1.0 - tanh(p[4] * d_lo));
        D->qfrc[e->stop_dadr[n]] = s_hi * (-p[2] * d_hi - p[3] * rdot) + s_lo * (-p[2] * d_lo - p[3] * rdot);
    }
}

/* `n` substeps of the external variant on D's current state and controls. */
static void ext_substeps(const ext_model *e, const ext_data *D, int n) {
    for (int s = 0; s < n; ++s) {
        e->step1(e->m, D->d);
        ext_apply(e, D);
        e->step2(e->m, D->d);
    }
}


/* rollout() over env steps of the external variant, on the main data (the same bound). */
int ext_rollout(const ext_model *e, int T, const double *c, const double *G, double *X, double *U,
                const stage_bound *b) {
    const ext_data *D = &e->data;
    int nq = e->nq, nv = e->nv, nu = e->nu, nx = nq + nv;
    double partial = 0.0;
    for (int k = 0; k < T; ++k) {
        const double *xk = X + (size_t)k * nx;
        double *uk = U + (size_t)k * nu;
        feedback(nx, nu, k, c, G, xk, uk, D->ctrl);
        if (b) {
            partial += stage_term(b, nx, nu, k, xk, uk);
            if (partial > b->bound) return k;
        }
        ext_substeps(e, D, e->substeps);
        double *xn = X + (size_t)(k + 1) * nx;
        memcpy(xn, D->qpos, sizeof(double) * nq);
        memcpy(xn + nq, D->qvel, sizeof(double) * nv);
    }
    return T;
}

/* The linearisation's contact-solver warm start, as validate/sim.py Linearizer computes it, on the
 * main data: the state and controls set, the warm start and the applied forces zeroed, mj_forward,
 * the force law, mj_forward again; its qacc. */
static void ext_warm(const ext_model *e, const double *x, const double *u, double *warm) {
    const ext_data *D = &e->data;
    set_point(D->qpos, D->qvel, D->ctrl, D->warm, D->xfrc, D->qfrc, e->nq, e->nv, e->nu, e->nbody, x, u);
    e->forward(e->m, D->d);
    ext_apply(e, D);
    e->forward(e->m, D->d);
    memcpy(warm, D->qacc, sizeof(double) * e->nv);
}

static void ext_set(const ext_model *e, const ext_data *D, const double *x, const double *u, const double *warm) {
    memcpy(D->qpos, x, sizeof(double) * e->nq);
    memcpy(D->qvel, x + e->nq, sizeof(double) * e->nv);
    memcpy(D->ctrl, u, sizeof(double) * e->nu);
    memcpy(D->warm, warm, sizeof(double) * e->nv);
}

static void ext_get(const ext_model *e, const ext_data *D, double *out) {
    memcpy(out, D->qpos, sizeof(double) * e->nq);
    memcpy(out + e->nq, D->qvel, sizeof(double) * e->nv);
}

/* Linearizer._step: one env step from (x, u) with the solver warm start, on the main data. */
static void ext_step_from(const ext_model *e, const double *x, const double *u, const double *warm, double *out) {
    ext_set(e, &e->data, x, u, warm);
    ext_substeps(e, &e->data, e->substeps);
    ext_get(e, &e->data, out);
}

/* The same env step from (x with velocity v, u) when only the velocities (skip = 1) or only the
 * controls (skip = 2) differ from the point whose position stage (and, for skip = 2, velocity
 * stage) the aux data holds: the first substep skips those stages, as mjd_transitionFD does
 * (mj_stepSkip); the others run on the main data. The aux data's position-stage results are
 * left untouched (mj_step2 integrates qpos, qvel but recomputes no kinematics). */
static void ext_step_skip(const ext_model *e, const double *x, const double *u, const double *warm, int skip,
                          double *out) {
    const ext_data *A = &e->aux, *D = &e->data;
    ext_set(e, A, x, u, warm);
    if (skip == 1) e->fwd_velocity(e->m, A->d);
    ext_apply(e, A);
    e->step2(e->m, A->d);
    memcpy(D->qpos, A->qpos, sizeof(double) * e->nq);
    memcpy(D->qvel, A->qvel, sizeof(double) * e->nv);
    memcpy(D->ctrl, A->ctrl, sizeof(double) * e->nu);
    memcpy(D->warm, A->warm, sizeof(double) * e->nv);
    ext_substeps(e, D, e->substeps - 1);
    ext_get(e, D, out);
}

/* Linearizer.__call__'s own finite differences: A (nx, nx), B (nx, nu) row-major, nx = nq + nv
 * (= 2 nv: hinge and slide joints only, checked by the caller); limited[j] != 0 where actuator
 * j is ctrllimited to [lo, hi]; work: 4 nx + 2 nu + nv doubles. The contact solver's warm start
 * at (x, u) is computed first (ext_warm, on the main data, as Linearizer.__call__ does before
 * its own loop). The same perturbations, one-sided
 * rule at the control limits and divisions as the Python loop; the columns of B first, then
 * those of the velocities (their first substeps reuse the aux data's stages computed once at
 * (x, u): mj_step1 there), then the positions (full steps). The data's time and applied
 * forces are the caller's (Linearizer._set); the laws rewrite the forces they own. */
static void ext_linearize(const ext_model *e, const double *x, const double *u, double eps, int centred,
                          const double *lo, const double *hi, const int *limited, double *A, double *B,
                          double *work) {
    int nq = e->nq, nx = e->nq + e->nv, nu = e->nu;
    double *base = work, *up = work + nx, *dn = work + 2 * nx, *xp = work + 3 * nx, *uu = work + 4 * nx;
    double *um = uu + nu, *warm = um + nu;
    ext_warm(e, x, u, warm);
    ext_set(e, &e->aux, x, u, warm);
    e->step1(e->m, e->aux.d); /* the position and velocity stages at (x, u), kept in aux */
    if (!centred) ext_step_skip(e, x, u, warm, 2, base);
    for (int j = 0; j < nu; ++j) { /* controls: position and velocity stages reused */
        memcpy(uu, u, sizeof(double) * nu);
        memcpy(um, u, sizeof(double) * nu);
        uu[j] = u[j] + eps; /* as in Python: u + du, du[j] = eps */
        um[j] = u[j] - eps;
        int can_up = !(limited[j] && u[j] + eps > hi[j]);
        int can_down = !(limited[j] && u[j] - eps < lo[j]);
        if (!centred && can_up) {
            ext_step_skip(e, x, uu, warm, 2, up);
            for (int r = 0; r < nx; ++r) B[r * nu + j] = (up[r] - base[r]) / eps;
        } else if (!centred) {
            ext_step_skip(e, x, um, warm, 2, dn);
            for (int r = 0; r < nx; ++r) B[r * nu + j] = (base[r] - dn[r]) / eps;
        } else if (can_up && can_down) {
            ext_step_skip(e, x, uu, warm, 2, up);
            ext_step_skip(e, x, um, warm, 2, dn);
            for (int r = 0; r < nx; ++r) B[r * nu + j] = (up[r] - dn[r]) / (2 * eps);
        } else if (can_up) {
            ext_step_skip(e, x, uu, warm, 2, up);
            ext_step_skip(e, x, u, warm, 2, dn);
            for (int r = 0; r < nx; ++r) B[r * nu + j] = (up[r] - dn[r]) / eps;
        } else {
            ext_step_skip(e, x, u, warm, 2, up);
            ext_step_skip(e, x, um, warm, 2, dn);
            for (int r = 0; r < nx; ++r) B[r * nu + j] = (up[r] - dn[r]) / eps;
        }
    }
    memcpy(xp, x, sizeof(double) * nx);
    for (int i = nx - 1; i >= 0; --i) { /* velocities (position stage reused), then positions */
        int skip = i >= nq ? 1 : 0;
        xp[i] = x[i] + eps;
        if (skip) ext_step_skip(e, xp, u, warm, 1, up);
        else ext_step_from(e, xp, u, warm, up);
        if (centred) {
            xp[i] = x[i] - eps;
            if (skip) ext_step_skip(e, xp, u, warm, 1, dn);
            else ext_step_from(e, xp, u, warm, dn);
            for (int r = 0; r < nx; ++r) A[r * nx + i] = (up[r] - dn[r]) / (2 * eps);
        } else {
            for (int r = 0; r < nx; ++r) A[r * nx + i] = (up[r] - base[r]) / eps;
        }
        xp[i] = x[i];
    }
}

/* ext_linearize at n points (X (n, nx), U (n, nu)) in one call, each with its warm start computed
 * here: A (n, nx, nx), B (n, nx, nu). What the MPC's DirectDynamics.linearize needs per iteration,
 * without a Python call per step. */
void ext_linearize_many(const ext_model *e, int n, const double *X, const double *U, double eps, int centred,
                        const double *lo, const double *hi, const int *limited, double *A, double *B,
                        double *work) {
    int nx = e->nq + e->nv, nu = e->nu;
    for (int k = 0; k < n; ++k)
        ext_linearize(e, X + (size_t)k * nx, U + (size_t)k * nu, eps, centred, lo, hi, limited,
                      A + (size_t)k * nx * nx, B + (size_t)k * nx * nu, work);
}

/* 4. MuJoCo's own finite differences (mjd_transitionFD) at n points of a MuJoCo-contact variant,
 * as validate/sim.py Linearizer.__call__ does them one Python call at a time: per point the
 * point is set (set_point), mj_forward,
 * then mjd_transitionFD into A (n, nx, nx) and B (n, nx, nu). fd and forward point into the
 * bindings' libmujoco; qpos … qfrc are the caller's MjData arrays. */
typedef void (*mjd_fd_fn)(const void *m, void *d, double eps, unsigned char centred, double *A, double *B,
                          double *C, double *D);

void fd_linearize_many(mjd_fd_fn fd, mj_step_fn forward, const void *m, void *d, double *qpos, double *qvel,
                       double *ctrl, double *warm, double *xfrc, double *qfrc, int nq, int nv, int nu, int nbody,
                       int n, const double *X, const double *U, double eps, int centred, double *A, double *B) {
    int nx = nq + nv;
    for (int k = 0; k < n; ++k) {
        set_point(qpos, qvel, ctrl, warm, xfrc, qfrc, nq, nv, nu, nbody, X + (size_t)k * nx, U + (size_t)k * nu);
        forward(m, d);
        fd(m, d, eps, (unsigned char)(centred != 0), A + (size_t)k * nx * nx, B + (size_t)k * nx * nu, NULL, NULL);
    }
}
