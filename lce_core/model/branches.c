/* Maxwell branches at the quadrature points: the backward-Euler update of
 * eq 75 (E.6-E.7) and its condensed tangent, one (branch, point) row at a time.
 *
 * Plane problems keep every tensor of the update block structured,
 * [[a, b, 0], [c, d, 0], [0, 0, e]], so tensors are their five entries
 * (a, b, c, d, e) and products cost nine multiplications. lce_core/fem/branches.py
 * states the scheme; the branch energy is lce_core.model.energy.psi_semisoft with
 * μ = 1 (eq 59), written here in closed form (its value, gradient and Hessian
 * are held to the UFL expression by tests/test_viscous.py).
 *
 * The cross-linking director n0 = n(θ0) is the constant θ0 of k[], plus, with a director imperfection,
 * a texture δθ0 per point (dth0), so that the branches see the n0(x) of the equilibrium branch.
 *
 * Rows are processed LANES at a time in GCC vector types (vd): every lane is one
 * row and follows exactly its own Newton iteration (a converged lane is frozen),
 * so results do not depend on how rows are grouped; the compiler maps vd to the
 * host's SIMD registers (4 doubles with AVX2).
 */
#include <math.h>
#include <string.h>

#include "branches.h"

#define LANES 4
typedef double vd __attribute__((vector_size(8 * LANES)));
typedef long vl __attribute__((vector_size(8 * LANES)));

static inline vd bc(double s)
{
    vd v;
    for (int l = 0; l < LANES; ++l) v[l] = s;
    return v;
}

static inline vd sel(vl m, vd a, vd b) { return (vd)((m & (vl)a) | (~m & (vl)b)); }
static inline vd vabs(vd a) { return sel(a < 0.0, -a, a); }

/* block products on five entries */
static void mul5(const vd *A, const vd *B, vd *C)
{
    C[0] = A[0] * B[0] + A[1] * B[2];
    C[1] = A[0] * B[1] + A[1] * B[3];
    C[2] = A[2] * B[0] + A[3] * B[2];
    C[3] = A[2] * B[1] + A[3] * B[3];
    C[4] = A[4] * B[4];
}

static void tr5(const vd *A, vd *T)
{
    T[0] = A[0]; T[1] = A[2]; T[2] = A[1]; T[3] = A[3]; T[4] = A[4];
}

static void inv5(const vd *A, vd *I)
{
    vd d = A[0] * A[3] - A[1] * A[2];
    I[0] = A[3] / d; I[1] = -A[1] / d; I[2] = -A[2] / d; I[3] = A[0] / d;
    I[4] = 1.0 / A[4];
}

/* Gaussian elimination with partial pivoting, lane by lane: B (n x m) <- A^{-1} B, A (n x n)
 * destroyed. The pivot row is brought up by conditional swaps (each lane its own largest
 * |a_ik|). A zero pivot leaves non-finite values, which the callers test. */
static void solve(int n, int m, vd *a, vd *b)
{
    for (int k = 0; k < n; ++k) {
        for (int i = k + 1; i < n; ++i) {
            vl swap = vabs(a[i * n + k]) > vabs(a[k * n + k]);
            for (int j = k; j < n; ++j) {
                vd t = a[k * n + j];
                a[k * n + j] = sel(swap, a[i * n + j], t);
                a[i * n + j] = sel(swap, t, a[i * n + j]);
            }
            for (int j = 0; j < m; ++j) {
                vd t = b[k * m + j];
                b[k * m + j] = sel(swap, b[i * m + j], t);
                b[i * m + j] = sel(swap, t, b[i * m + j]);
            }
        }
        vd inv = 1.0 / a[k * n + k];
        for (int i = k + 1; i < n; ++i) {
            vd f = a[i * n + k] * inv;
            for (int j = k + 1; j < n; ++j) a[i * n + j] -= f * a[k * n + j];
            for (int j = 0; j < m; ++j) b[i * m + j] -= f * b[k * m + j];
        }
    }
    for (int k = n - 1; k >= 0; --k) {
        vd inv = 1.0 / a[k * n + k];
        for (int j = 0; j < m; ++j) {
            vd s = b[k * m + j];
            for (int i = k + 1; i < n; ++i) s -= a[k * n + i] * b[i * m + j];
            b[k * m + j] = s * inv;
        }
    }
}

typedef struct { vd n[2]; vd n0[2]; } Directors; /* n(θ), n(θ0) per lane: fixed over a local Newton */

/* Row rw0 + l of lane l (a short last block repeats the last point; its lanes are not stored). */
static inline long lane_point(long p0, int l, long npts) { return p0 + l < npts ? p0 + l : npts - 1; }

/* θ0 of each lane: k[K_THETA0] plus the texture δθ0 of the lane's point (dth0 NULL: none). Without a
 * texture every lane is k[K_THETA0] itself, so the lanes multiply by the very numbers a scalar θ0 did. */
static vd reference_angles(const double *k, const double *dth0, long p0, long npts)
{
    vd t = bc(k[K_THETA0]);
    if (dth0)
        for (int l = 0; l < LANES; ++l) t[l] += dth0[lane_point(p0, l, npts)];
    return t;
}

static Directors directors(vd theta, vd theta0)
{
    Directors d;
    for (int l = 0; l < LANES; ++l) {
        d.n[0][l] = cos(theta[l]);
        d.n[1][l] = sin(theta[l]);
        d.n0[0][l] = cos(theta0[l]);
        d.n0[1][l] = sin(theta0[l]);
    }
    return d;
}

/* ψ̂(x), g = ∂ψ̂/∂x (6) and, unless H is NULL, H = ∂²ψ̂/∂x² (6 x 6, row-major) at
 * x = (Fe11, Fe12, Fe21, Fe22, Fe33, θ).
 *
 * With f the in-plane block of Fe, z = Fe33, n = (cos θ, sin θ), n0 = (cos θ0, sin θ0)
 * and t0 = (-sin θ0, cos θ0), the three quadratic invariants of eqs 61-65 are
 *     Q1 = |f|² + z²,   QK = Q1 + (r-1)|f n0|² + (1/r-1)(r u² + v²),   V2 = v²,
 *     u = n·f n0,   v = n·f t0
 * (tr K̄ = J^{-2/3} QK since l0 = I + (r-1) n0⊗n0 and l^{-1} = I + (1/r-1) n⊗n; the
 * semi-soft norm is J^{-2/3} v² since I - n0⊗n0 = t0⊗t0 in the plane), and with
 * j = J^{-2/3}, J = det Fe,
 *     ψ̂ = ½ (X + 2 (μa/μ0) X²) + ½ ā(Y) W,   X = j QK - 3,  Y = j Q1 - 3,  W = j V2,
 *     ā(Y) = a0 / (m Y + 1) + ap.
 * Derivatives: ψ̂ = Φ(y), y = (Q1, QK, V2, J), so ∇ψ̂ = Φ_k ∇y_k and
 * ∇²ψ̂ = Φ_k ∇²y_k + Φ_kl ∇y_k ∇y_lᵀ. The ∇²y_k are constant or sparse except for the
 * outer products ∇u ∇uᵀ, ∇v ∇vᵀ in ∇²(u²), ∇²(v²); those join the Φ_kl term as two more
 * rows of the gradient matrix (weights wu, wv below). */
static vd semisoft(const vd *x, const double *k, const Directors *dir, vd *g, vd *H)
{
    const vd *f = x, z = x[4];
    const double r = k[K_R], beta = k[K_MUA], a0 = k[K_A0], ap = k[K_AP], m = k[K_M];
    const vd *n = dir->n, dn[2] = {-n[1], n[0]};
    const vd *n0 = dir->n0, t0[2] = {-n0[1], n0[0]};
    /* entry a of f is f_ij with i = a >> 1, j = a & 1 */
    vd fn0[2], ft0[2];
    for (int i = 0; i < 2; ++i) {
        fn0[i] = f[2 * i] * n0[0] + f[2 * i + 1] * n0[1];
        ft0[i] = f[2 * i] * t0[0] + f[2 * i + 1] * t0[1];
    }
    const vd u = n[0] * fn0[0] + n[1] * fn0[1], v = n[0] * ft0[0] + n[1] * ft0[1];
    /* rows of the gradient matrix: ∇Q1, ∇QK, ∇V2, ∇J, ∇u, ∇v */
    vd G[6][6];
    for (int a = 0; a < 4; ++a) {
        const int i = a >> 1, j = a & 1;
        G[4][a] = n[i] * n0[j];
        G[5][a] = n[i] * t0[j];
    }
    G[4][4] = G[5][4] = bc(0.0);
    G[4][5] = dn[0] * fn0[0] + dn[1] * fn0[1];
    G[5][5] = dn[0] * ft0[0] + dn[1] * ft0[1];
    const double cg = r - 1.0, cn = 1.0 / r - 1.0;
    const vd Q1 = f[0] * f[0] + f[1] * f[1] + f[2] * f[2] + f[3] * f[3] + z * z;
    const vd QK = Q1 + cg * (fn0[0] * fn0[0] + fn0[1] * fn0[1]) + cn * (r * u * u + v * v);
    const vd V2 = v * v;
    const vd d = f[0] * f[3] - f[1] * f[2], J = d * z;
    for (int a = 0; a < 4; ++a) G[0][a] = 2.0 * f[a];
    G[0][4] = 2.0 * z;
    G[0][5] = bc(0.0);
    for (int a = 0; a < 6; ++a) {
        G[1][a] = G[0][a] + cn * (2.0 * r * u * G[4][a] + 2.0 * v * G[5][a]);
        G[2][a] = 2.0 * v * G[5][a];
    }
    for (int a = 0; a < 4; ++a) G[1][a] += 2.0 * cg * fn0[a >> 1] * n0[a & 1];
    G[3][0] = f[3] * z; G[3][1] = -f[2] * z; G[3][2] = -f[1] * z; G[3][3] = f[0] * z; G[3][4] = d; G[3][5] = bc(0.0);

    /* no branch energy at det Fe <= 0: NaN in every output of that lane, as the UFL expression */
    const vd poison = sel(J > 0.0, bc(0.0), bc(NAN));
    vd cj;
    for (int l = 0; l < LANES; ++l) cj[l] = cbrt(J[l]);
    const vd jj = 1.0 / (cj * cj) + poison, j1 = -2.0 / 3.0 * jj / J, j2 = 10.0 / 9.0 * jj / (J * J);
    const vd X = jj * QK - 3.0, Y = jj * Q1 - 3.0, W = jj * V2;
    /* X, Y, W as functions of y: gradients and the nonzero second derivatives */
    const vd zero = bc(0.0);
    const vd dX[4] = {zero, jj, zero, QK * j1}, dY[4] = {jj, zero, zero, Q1 * j1}, dW[4] = {zero, zero, jj, V2 * j1};
    const vd P1 = 0.5 + 2.0 * beta * X;
    const double P2 = 2.0 * beta;
    const vd den = m * Y + 1.0;
    const vd A = a0 / den + ap, A1 = -a0 * m / (den * den), A2 = 2.0 * a0 * m * m / (den * den * den);
    vd Phi[4];
    for (int i = 0; i < 4; ++i) Phi[i] = P1 * dX[i] + 0.5 * (A1 * dY[i] * W + A * dW[i]);
    for (int a = 0; a < 6; ++a) g[a] = Phi[0] * G[0][a] + Phi[1] * G[1][a] + Phi[2] * G[2][a] + Phi[3] * G[3][a];
    const vd psi = 0.5 * (X + 2.0 * beta * X * X) + 0.5 * A * W;
    if (!H) return psi;

    /* Φ_kl, with ∂²X/∂QK∂J = ∂²Y/∂Q1∂J = ∂²W/∂V2∂J = j', ∂²(·)/∂J² = (QK, Q1, V2) j'' */
    vd Wt[6][6];
    for (int i = 0; i < 6; ++i)
        for (int j = 0; j < 6; ++j) Wt[i][j] = zero;
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j)
            Wt[i][j] = P2 * dX[i] * dX[j] + 0.5 * (A2 * dY[i] * dY[j] * W + A1 * (dY[i] * dW[j] + dY[j] * dW[i]));
    Wt[1][3] += P1 * j1; Wt[3][1] += P1 * j1;
    Wt[0][3] += 0.5 * A1 * W * j1; Wt[3][0] += 0.5 * A1 * W * j1;
    Wt[2][3] += 0.5 * A * j1; Wt[3][2] += 0.5 * A * j1;
    Wt[3][3] += P1 * QK * j2 + 0.5 * A1 * W * Q1 * j2 + 0.5 * A * V2 * j2;
    /* the outer products of ∇²QK = ... + cn (2r ∇u∇uᵀ + 2 ∇v∇vᵀ) and ∇²V2 = 2 ∇v∇vᵀ + ... */
    Wt[4][4] = 2.0 * r * cn * Phi[1];
    Wt[5][5] = 2.0 * cn * Phi[1] + 2.0 * Phi[2];
    vd T[6][6]; /* T = Wt G */
    for (int i = 0; i < 6; ++i)
        for (int a = 0; a < 6; ++a) {
            vd t = zero;
            for (int l = 0; l < 6; ++l) t += Wt[i][l] * G[l][a];
            T[i][a] = t;
        }
    for (int a = 0; a < 6; ++a)
        for (int b = a; b < 6; ++b) {
            vd h = zero;
            for (int i = 0; i < 6; ++i) h += G[i][a] * T[i][b];
            H[a * 6 + b] = h;
        }
    /* the sparse parts Φ_k ∇²y_k: 2 (Φ_Q1 + Φ_QK) on the F block, 2 cg Φ_QK n0_j n0_l δ_ik,
     * the θ-derivatives of u and v (∂²u/∂f_a∂θ = (dn f-row) n0, ∂²u/∂θ² = -u), ∇²J */
    for (int a = 0; a < 5; ++a) H[a * 6 + a] += 2.0 * (Phi[0] + Phi[1]);
    const vd wg = 2.0 * cg * Phi[1];
    H[0 * 6 + 0] += wg * n0[0] * n0[0]; H[0 * 6 + 1] += wg * n0[0] * n0[1]; H[1 * 6 + 1] += wg * n0[1] * n0[1];
    H[2 * 6 + 2] += wg * n0[0] * n0[0]; H[2 * 6 + 3] += wg * n0[0] * n0[1]; H[3 * 6 + 3] += wg * n0[1] * n0[1];
    const vd wu = 2.0 * r * cn * Phi[1] * u, wv = (2.0 * cn * Phi[1] + 2.0 * Phi[2]) * v;
    for (int a = 0; a < 4; ++a) {
        const int i = a >> 1, j = a & 1;
        H[a * 6 + 5] += wu * dn[i] * n0[j] + wv * dn[i] * t0[j];
    }
    H[35] -= wu * u + wv * v;
    const vd w3 = Phi[3];
    H[0 * 6 + 3] += w3 * z; H[1 * 6 + 2] -= w3 * z;
    H[0 * 6 + 4] += w3 * f[3]; H[3 * 6 + 4] += w3 * f[0]; H[1 * 6 + 4] -= w3 * f[2]; H[2 * 6 + 4] -= w3 * f[1];
    for (int a = 0; a < 6; ++a)
        for (int b = 0; b < a; ++b) H[a * 6 + b] = H[b * 6 + a];
    return psi;
}

/* The energy alone, for tests: x (rows x 6) -> out (rows x 43) = (ψ̂, ∇ψ̂, ∇²ψ̂); dth0: per row. */
void branch_energy(long rows, const double *k, const double *dth0, const double *x, double *out)
{
    for (long r0 = 0; r0 < rows; r0 += LANES) {
        vd xv[6], g[6], H[36];
        for (int l = 0; l < LANES; ++l) {
            long r = r0 + l < rows ? r0 + l : rows - 1; /* a short last block repeats its last row */
            for (int i = 0; i < 6; ++i) xv[i][l] = x[6 * r + i];
        }
        Directors dir = directors(xv[5], reference_angles(k, dth0, r0, rows));
        vd psi = semisoft(xv, k, &dir, g, H);
        for (int l = 0; l < LANES && r0 + l < rows; ++l) {
            double *o = out + 43 * (r0 + l);
            o[0] = psi[l];
            for (int i = 0; i < 6; ++i) o[1 + i] = g[i][l];
            for (int i = 0; i < 36; ++i) o[7 + i] = H[i][l];
        }
    }
}

/* One block of rows of the backward-Euler problem at Fv: R = Fv - Fv_n - c M̂ Fv (5), the
 * branch stress S = μ (∂ψ̂/∂F, ∂ψ̂/∂θ) (6), μ ψ̂ and μ M̂:Lv; unless dR is NULL also ∂R/∂Fv
 * (5 x 5, dR[i*5+j] = ∂R_i/∂Fv_j), which needs the Hessian of ψ̂ (three quarters of the
 * work), and unless dSdg is NULL the tangent pieces ∂S/∂g (6 x 6), ∂S/∂Fv (6 x 5), ∂R/∂g
 * (5 x 6). g = (F11, F12, F21, F22, F33, θ). Chain rule through Fe = F Fv^{-1}:
 *     δFe = δF Fv^{-1},  δFe = -Fe δFv Fv^{-1},  M̂ = Feᵀ P̂e,  δM̂ = δFeᵀ P̂e + Feᵀ δP̂e. */
static void row(const vd *fv, const vd *fvn, const vd *gr, double c, double mu, double inv_dt, const double *k,
                const Directors *dir, vd *R, vd *dR, vd *S, vd *psi, vd *D, vd *dSdg, vd *dSdv, vd *dRdg)
{
    const vd zero = bc(0.0), one = bc(1.0);
    vd Fvi[5], FviT[5], Fe[5], FeT[5], x[6], g[6], H[36];
    inv5(fv, Fvi);
    tr5(Fvi, FviT);
    mul5(gr, Fvi, Fe);
    tr5(Fe, FeT);
    for (int i = 0; i < 5; ++i) x[i] = Fe[i];
    x[5] = gr[5];
    const vd p = semisoft(x, k, dir, g, (dR || dSdg) ? H : NULL);
    const vd *Pe = g;
    vd M[5], MFv[5], t[5];
    mul5(FeT, Pe, M);
    mul5(M, fv, MFv);
    for (int i = 0; i < 5; ++i) R[i] = fv[i] - fvn[i] - c * MFv[i];
    for (int q = 0; q < 5 && dR; ++q) {
        vd E[5] = {zero, zero, zero, zero, zero}, EFvi[5], dFe[5], dFeT[5], hF[5], dM[5], dMFv[5], ME[5];
        E[q] = one;
        mul5(E, Fvi, EFvi);
        mul5(Fe, EFvi, dFe);
        for (int i = 0; i < 5; ++i) dFe[i] = -dFe[i];
        for (int i = 0; i < 5; ++i) {
            vd s = zero;
            for (int j = 0; j < 5; ++j) s += H[i * 6 + j] * dFe[j];
            hF[i] = s;
        }
        tr5(dFe, dFeT);
        mul5(dFeT, Pe, dM);
        mul5(FeT, hF, t);
        for (int i = 0; i < 5; ++i) dM[i] += t[i];
        mul5(dM, fv, dMFv);
        mul5(M, E, ME);
        for (int i = 0; i < 5; ++i) dR[i * 5 + q] = E[i] - c * (dMFv[i] + ME[i]);
        if (dSdv) { /* ∂S/∂Fv_q: δP̂e Fv^{-T} + P̂e δFv^{-T}, δFv^{-1} = -Fv^{-1} E Fv^{-1} */
            vd dFvi[5], dFviT[5], a1[5], a2[5];
            mul5(Fvi, EFvi, dFvi);
            for (int i = 0; i < 5; ++i) dFvi[i] = -dFvi[i];
            tr5(dFvi, dFviT);
            mul5(hF, FviT, a1);
            mul5(Pe, dFviT, a2);
            vd sth = zero;
            for (int j = 0; j < 5; ++j) sth += H[5 * 6 + j] * dFe[j];
            for (int i = 0; i < 5; ++i) dSdv[i * 5 + q] = mu * (a1[i] + a2[i]);
            dSdv[5 * 5 + q] = mu * sth;
        }
    }
    mul5(Pe, FviT, t);
    for (int i = 0; i < 5; ++i) S[i] = mu * t[i];
    S[5] = mu * g[5];
    *psi = mu * p;
    vd dv[5], Lv[5];
    for (int i = 0; i < 5; ++i) dv[i] = fv[i] - fvn[i];
    mul5(dv, Fvi, Lv);
    vd ml = zero;
    for (int i = 0; i < 5; ++i) ml += M[i] * Lv[i];
    *D = mu * ml * inv_dt;
    if (!dSdg) return;
    for (int q = 0; q < 6; ++q) { /* along g_q: δFe = E Fv^{-1} (q < 5), δθ (q = 5) */
        vd dFe[5] = {zero, zero, zero, zero, zero}, dFeT[5], dPe[5], a1[5], a2[5], a3[5], sth;
        if (q < 5) {
            vd E[5] = {zero, zero, zero, zero, zero};
            E[q] = one;
            mul5(E, Fvi, dFe);
            for (int i = 0; i < 5; ++i) {
                vd s = zero;
                for (int j = 0; j < 5; ++j) s += H[i * 6 + j] * dFe[j];
                dPe[i] = s;
            }
            sth = zero;
            for (int j = 0; j < 5; ++j) sth += H[5 * 6 + j] * dFe[j];
        } else {
            for (int i = 0; i < 5; ++i) dPe[i] = H[i * 6 + 5];
            sth = H[35];
        }
        mul5(dPe, FviT, a1);
        for (int i = 0; i < 5; ++i) dSdg[i * 6 + q] = mu * a1[i];
        dSdg[5 * 6 + q] = mu * sth;
        tr5(dFe, dFeT);
        mul5(dFeT, Pe, a2);
        mul5(FeT, dPe, a3);
        for (int i = 0; i < 5; ++i) a2[i] += a3[i];
        mul5(a2, fv, a3);
        for (int i = 0; i < 5; ++i) dRdg[i * 6 + q] = -c * a3[i];
    }
}

/* All branches of all points advanced to g over Δt (c_b = Δt/τ_b, mu_b = μ_b/μ0):
 * Fv (nb x npts x 5) holds the last solution on entry, is moved by the predictor
 * dFv/dg (g - g_last) (dFv_dg nb x npts x 5 x 6, from the last tangent) and holds the
 * solution on exit; S (npts x 6), psi, D (npts) receive the sums over branches. Newton
 * per row until max|R| < tol. Returns the number of rows that did not converge;
 * stats = (residual evaluations, max iterations, max |R| over the failed rows). */
long branch_update(long npts, int nb, const double *k, const double *dth0, const double *cb, const double *mub,
                   double inv_dt, const double *g, const double *g_last, const double *dFv_dg, const double *Fvn,
                   double *Fv, double tol, int max_it, double *S, double *psi, double *D, double *stats)
{
    long failed = 0, evaluations = 0;
    int most = 0;
    double worst = 0.0;
    memset(S, 0, 6 * npts * sizeof(double));
    memset(psi, 0, npts * sizeof(double));
    memset(D, 0, npts * sizeof(double));
    for (int b = 0; b < nb; ++b)
        for (long p0 = 0; p0 < npts; p0 += LANES) {
            vd x[5], xn[5], gr[6];
            for (int l = 0; l < LANES; ++l) {
                const long p = lane_point(p0, l, npts), rw = b * npts + p;
                const double *X = dFv_dg + 30 * rw;
                double dg[6];
                for (int j = 0; j < 6; ++j) {
                    gr[j][l] = g[6 * p + j];
                    dg[j] = g[6 * p + j] - g_last[6 * p + j];
                }
                for (int i = 0; i < 5; ++i) {
                    double xi = Fv[5 * rw + i];
                    for (int j = 0; j < 6; ++j) xi += X[i * 6 + j] * dg[j];
                    x[i][l] = xi;
                    xn[i][l] = Fvn[5 * rw + i];
                }
            }
            const Directors dir = directors(gr[5], reference_angles(k, dth0, p0, npts));
            int state[LANES] = {0}; /* 0 iterating, 1 converged, 2 failed */
            double err[LANES];
            vd R[5], dR[25], s[6], ps, d;
            int it;
            for (it = 0; it < max_it; ++it) {
                /* the residual alone first: a converged row never needs its Jacobian here
                 * (branch_tangent forms it again at the converged state) */
                row(x, xn, gr, cb[b], mub[b], inv_dt, k, &dir, R, NULL, s, &ps, &d, NULL, NULL, NULL);
                int iterating = 0;
                for (int l = 0; l < LANES; ++l) {
                    if (state[l]) continue;
                    if (p0 + l < npts) ++evaluations;
                    double e = 0.0;
                    for (int i = 0; i < 5; ++i) e = isfinite(R[i][l]) ? fmax(e, fabs(R[i][l])) : NAN;
                    err[l] = e;
                    if (e < tol) {
                        state[l] = 1;
                        if (it > most && p0 + l < npts) most = it;
                    } else if (isnan(e)) {
                        state[l] = 2;
                    } else {
                        ++iterating;
                    }
                }
                if (!iterating) break;
                row(x, xn, gr, cb[b], mub[b], inv_dt, k, &dir, R, dR, s, &ps, &d, NULL, NULL, NULL);
                solve(5, 1, dR, R);
                vl moving;
                for (int l = 0; l < LANES; ++l) moving[l] = state[l] ? 0 : -1;
                for (int i = 0; i < 5; ++i) x[i] = sel(moving, x[i] - R[i], x[i]);
            }
            /* converged lanes kept their x, so this last evaluation is theirs */
            for (int l = 0; l < LANES && p0 + l < npts; ++l) {
                const long p = p0 + l, rw = b * npts + p;
                if (state[l] != 1) {
                    ++failed;
                    worst = (isnan(err[l]) || isnan(worst)) ? NAN : fmax(worst, err[l]);
                    continue;
                }
                for (int i = 0; i < 5; ++i) Fv[5 * rw + i] = x[i][l];
                for (int i = 0; i < 6; ++i) S[6 * p + i] += s[i][l];
                psi[p] += ps[l];
                D[p] += d[l];
            }
        }
    stats[0] = (double)evaluations;
    stats[1] = (double)most;
    stats[2] = worst;
    return failed;
}

/* The condensed tangent at the state of the last update: for every row
 * dFv/dg = -(∂R/∂Fv)^{-1} ∂R/∂g (stored in dFv_dg, nb x npts x 5 x 6, the next predictor)
 * and A (npts x 6 x 6) = Σ_b ∂S/∂g + ∂S/∂Fv dFv/dg. A singular ∂R/∂Fv leaves NaN in A. */
void branch_tangent(long npts, int nb, const double *k, const double *dth0, const double *cb, const double *mub,
                    const double *g, const double *Fvn, const double *Fv, double *dFv_dg, double *A)
{
    memset(A, 0, 36 * npts * sizeof(double));
    for (int b = 0; b < nb; ++b)
        for (long p0 = 0; p0 < npts; p0 += LANES) {
            vd x[5], xn[5], gr[6];
            for (int l = 0; l < LANES; ++l) {
                const long p = lane_point(p0, l, npts), rw = b * npts + p;
                for (int j = 0; j < 6; ++j) gr[j][l] = g[6 * p + j];
                for (int i = 0; i < 5; ++i) {
                    x[i][l] = Fv[5 * rw + i];
                    xn[i][l] = Fvn[5 * rw + i];
                }
            }
            const Directors dir = directors(gr[5], reference_angles(k, dth0, p0, npts));
            vd R[5], dR[25], s[6], ps, d, dSdg[36], dSdv[30], X[30];
            row(x, xn, gr, cb[b], mub[b], 0.0, k, &dir, R, dR, s, &ps, &d, dSdg, dSdv, X);
            for (int i = 0; i < 30; ++i) X[i] = -X[i];
            solve(5, 6, dR, X);
            vd a[36];
            for (int i = 0; i < 6; ++i)
                for (int j = 0; j < 6; ++j) {
                    vd v = dSdg[i * 6 + j];
                    for (int q = 0; q < 5; ++q) v += dSdv[i * 5 + q] * X[q * 6 + j];
                    a[i * 6 + j] = v;
                }
            for (int l = 0; l < LANES && p0 + l < npts; ++l) {
                const long p = p0 + l, rw = b * npts + p;
                for (int i = 0; i < 30; ++i) dFv_dg[30 * rw + i] = X[i][l];
                for (int i = 0; i < 36; ++i) A[36 * p + i] += a[i][l];
            }
        }
}
