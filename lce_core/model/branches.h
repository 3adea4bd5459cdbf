/* The interface of branches.c, written once: branches.c includes this file, so the
 * compiler rejects a definition that departs from it, and lce_core/model/branch_kernel.py
 * hands the same text to cffi's cdef, so every call from Python is checked against it.
 * cdef takes no preprocessor directives: plain declarations only (no include guard,
 * no #define). Arrays are row-major doubles; their shapes are stated in branches.c. */

/* k[]: the material constants of the branch energy (eq 59), in this order */
enum { K_THETA0, K_MUA, K_R, K_A0, K_AP, K_M, NK };

/* dth0: the texture δθ0 of the cross-linking director per point (per row of branch_energy), so that
 * θ0 = k[K_THETA0] + dth0[p]; NULL: none, θ0 = k[K_THETA0] everywhere. */
void branch_energy(long rows, const double *k, const double *dth0, const double *x, double *out);

long branch_update(long npts, int nb, const double *k, const double *dth0, const double *cb, const double *mub,
                   double inv_dt, const double *g, const double *g_last, const double *dFv_dg, const double *Fvn,
                   double *Fv, double tol, int max_it, double *S, double *psi, double *D, double *stats);

void branch_tangent(long npts, int nb, const double *k, const double *dth0, const double *cb, const double *mub,
                    const double *g, const double *Fvn, const double *Fv, double *dFv_dg, double *A);
