//! The 8-DOF Lagrangian in closed form, and its structured solve.
//!
//! Every point mass is the rear hip plus arms along absolute angles
//! (SPEC section 2, [`canid_shared::kinematics`]):
//!
//! | mass | position |
//! | --- | --- |
//! | m0 rear toe | `H + r1 e1` |
//! | m1 rear leg | `H + d1 e1` |
//! | m2 rear body | `H + d2 e2` |
//! | m3 front body | `H + r2 e2 + a3 e3`, `a3 = r3 - d3` |
//! | m4 front leg | `H + r2 e2 + r3 e3 + d4 e4` |
//! | m5 front toe | `H + r2 e2 + r3 e3 + r4 e4` |
//!
//! with `e_i = (cos th_i, sin th_i)`, `n_i = (-sin th_i, cos th_i)`. With the
//! first moments `S_i` (the sum of `m a_i` over the masses hanging on angle
//! `i`) and second moments `T_ij` (`m a_i a_j` over the masses on both), the
//! mass matrix `M = sum m J^T J + diag(J2, J3)` is
//! `M[th_i, th_j] = T_ij cos(th_i - th_j)`, `M[x, th_i] = -S_i sin th_i`,
//! `M[y, th_i] = S_i cos th_i`, `M[th_k, r4] = m5 a_k sin(th4 - th_k)`,
//! `M[x|y, r] = m (cos, sin)` of its leg, `M[x, x] = M[y, y] = m_total`; the
//! rear leg (th1, r1) couples only to x and y. The velocity-product forces
//! `-sum m J^T Jdot qdot` follow from the same moments (see [`assemble`]).
//!
//! The physics tests check this against the point-mass kinetic energy (`T =
//! 1/2 qd^T M qd` exactly), a finite-difference Lagrangian, the Coriolis
//! identity `qd^T (Mdot qd / 2 + Q_vp) = 0`, and energy conservation.
//!
//! The solve uses the structure: with q ordered `[th1, r1 | th2, th3, th4, r4
//! | x, y]`, M is block-arrow shaped (a diagonal 2x2, a dense 4x4, both
//! coupled only to x, y), so one 4x4 `L D L^T` and a 2x2 Schur complement
//! solve it. `L D L^T` rather than Cholesky: no square roots, and with the
//! pivots' reciprocals kept a solve has no division at all (the solves were
//! chains of dependent divisions, a third of a closed-loop stride).

use canid_shared::{Coordinate, ModelParams, DOF};

/// The model constants the closed form needs, computed once.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChainConstants {
    m0: f64,
    m5: f64,
    total_mass: f64,
    /// m1 d1, m1 d1^2 (the rear leg mass).
    m1d1: f64,
    m1d1d1: f64,
    /// m4 d4, m4 d4^2 (the front leg mass).
    m4d4: f64,
    m4d4d4: f64,
    /// S2 = m2 d2 + (m3 + m4 + m5) r2 and T22 (with J2).
    s2: f64,
    t22: f64,
    /// S3 = m3 a3 + (m4 + m5) r3 and T33 (with J3).
    s3: f64,
    t33: f64,
    r2: f64,
    r3: f64,
    gravity: f64,
}

impl ChainConstants {
    /// The constants for these parameters.
    pub fn new(p: &ModelParams) -> ChainConstants {
        let a3 = p.r3 - p.d3;
        let front = p.m3 + p.m4 + p.m5;
        ChainConstants {
            m0: p.m0,
            m5: p.m5,
            total_mass: p.total_mass(),
            m1d1: p.m1 * p.d1,
            m1d1d1: p.m1 * p.d1 * p.d1,
            m4d4: p.m4 * p.d4,
            m4d4d4: p.m4 * p.d4 * p.d4,
            s2: p.m2 * p.d2 + front * p.r2,
            t22: p.m2 * p.d2 * p.d2 + front * p.r2 * p.r2 + p.j2,
            s3: p.m3 * a3 + (p.m4 + p.m5) * p.r3,
            t33: p.m3 * a3 * a3 + (p.m4 + p.m5) * p.r3 * p.r3 + p.j3,
            r2: p.r2,
            r3: p.r3,
            gravity: p.gravity,
        }
    }
}

/// cos and sin of the four angles, and of their differences.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Trig {
    /// cos th1..th4.
    pub c: [f64; 4],
    /// sin th1..th4.
    pub s: [f64; 4],
}

impl Trig {
    /// From the configuration.
    pub fn new(q: &[f64; DOF]) -> Trig {
        let mut c = [0.0; 4];
        let mut s = [0.0; 4];
        for i in 0..4 {
            let (si, ci) = q[i].sin_cos();
            c[i] = ci;
            s[i] = si;
        }
        Trig { c, s }
    }

    /// `cos(th_i - th_j)`, zero-based angle indices.
    fn cos_diff(&self, i: usize, j: usize) -> f64 {
        self.c[i] * self.c[j] + self.s[i] * self.s[j]
    }

    /// `sin(th_i - th_j)`.
    fn sin_diff(&self, i: usize, j: usize) -> f64 {
        self.s[i] * self.c[j] - self.c[i] * self.s[j]
    }
}

/// The trigonometry of the configuration last asked for, kept: the guards
/// after a step and the linearization at the start of the next one (and the
/// guards at the start of the next control period) are at the same angles.
/// Keyed by the angles' bits, so a hit returns exactly what
/// [`Trig::new`] would compute.
#[derive(Debug, Clone, Default)]
pub struct TrigMemo {
    last: core::cell::Cell<Option<([u64; 4], Trig)>>,
}

impl TrigMemo {
    /// `Trig::new(q)`, computed only when the angles changed since the last
    /// call.
    pub fn trig(&self, q: &[f64; DOF]) -> Trig {
        let key = core::array::from_fn(|i| q[i].to_bits());
        if let Some((last, trig)) = self.last.get() {
            if last == key {
                return trig;
            }
        }
        let trig = Trig::new(q);
        self.last.set(Some((key, trig)));
        trig
    }

    /// The trigonometry of `q` from the kept one by the angle-addition
    /// formulas, when every angle is within [`NEAR_ANGLE`] of the kept
    /// angles (the integrator's stages, a fraction of a step from its
    /// start), else `Trig::new(q)`; the kept one is not replaced. Within 2
    /// ulp of `Trig::new(q)` (tested), and cheaper (docs/performance.md).
    pub fn near(&self, q: &[f64; DOF]) -> Trig {
        if let Some((last, trig)) = self.last.get() {
            let delta: [f64; 4] = core::array::from_fn(|i| q[i] - f64::from_bits(last[i]));
            if delta.iter().all(|d| d.abs() <= NEAR_ANGLE) {
                return trig.shifted(&delta);
            }
        }
        Trig::new(q)
    }
}

/// How far [`TrigMemo::near`] extrapolates, rad: its series are exact to
/// below 1e-18 here.
pub const NEAR_ANGLE: f64 = 0.0625;

impl Trig {
    /// The trigonometry of the angles moved by `delta` (each at most
    /// [`NEAR_ANGLE`]): `sin(a + d) = sin a + (sin a (cos d - 1) + cos a
    /// sin d)`, with `cos d - 1` and `sin d` by their Taylor series to d^8
    /// and d^9 (the next terms are below 3e-19). Adding the small
    /// correction to sin a keeps the result within about an ulp.
    fn shifted(&self, delta: &[f64; 4]) -> Trig {
        let mut c = [0.0; 4];
        let mut s = [0.0; 4];
        for i in 0..4 {
            let d = delta[i];
            let d2 = d * d;
            let cos_minus_one =
                -d2 * (0.5 - d2 * (1.0 / 24.0 - d2 * (1.0 / 720.0 - d2 * (1.0 / 40320.0))));
            let sin = d
                * (1.0
                    - d2 * (1.0 / 6.0
                        - d2 * (1.0 / 120.0 - d2 * (1.0 / 5040.0 - d2 * (1.0 / 362880.0)))));
            s[i] = self.s[i] + (self.s[i] * cos_minus_one + self.c[i] * sin);
            c[i] = self.c[i] + (self.c[i] * cos_minus_one - self.s[i] * sin);
        }
        Trig { c, s }
    }
}

/// The rear and front toe positions and velocities, from the trigonometry.
pub fn toe_motion(
    k: &ChainConstants,
    q: &[f64; DOF],
    qd: &[f64; DOF],
    t: &Trig,
) -> [([f64; 2], [f64; 2]); 2] {
    use Coordinate::*;
    let (x, y) = (q[X1.index()], q[Y1.index()]);
    let (vx, vy) = (qd[X1.index()], qd[Y1.index()]);
    let (r1, r4) = (q[R1.index()], q[R4.index()]);
    let (r1d, r4d) = (qd[R1.index()], qd[R4.index()]);
    let w = [qd[0], qd[1], qd[2], qd[3]];
    let rear = (
        [x + r1 * t.c[0], y + r1 * t.s[0]],
        [
            vx + r1d * t.c[0] - r1 * w[0] * t.s[0],
            vy + r1d * t.s[0] + r1 * w[0] * t.c[0],
        ],
    );
    let front = (
        [
            x + k.r2 * t.c[1] + k.r3 * t.c[2] + r4 * t.c[3],
            y + k.r2 * t.s[1] + k.r3 * t.s[2] + r4 * t.s[3],
        ],
        [
            vx - k.r2 * w[1] * t.s[1] - k.r3 * w[2] * t.s[2] + r4d * t.c[3] - r4 * w[3] * t.s[3],
            vy + k.r2 * w[1] * t.c[1] + k.r3 * w[2] * t.c[2] + r4d * t.s[3] + r4 * w[3] * t.c[3],
        ],
    );
    [rear, front]
}

/// The mass matrix (full, symmetric, in q's order), written into `m`, and
/// the generalized forces from gravity and the velocity products, `-sum m
/// J^T (Jdot qd + g)`. `m` must come in all zeros: the entries M has no term
/// in stay as they are. It is the caller's so that the integrator's hot path
/// builds M where it keeps it instead of copying it out of a return value.
/// External forces on the toes are added by [`add_toe_forces`].
pub fn assemble(
    k: &ChainConstants,
    q: &[f64; DOF],
    qd: &[f64; DOF],
    t: &Trig,
    m: &mut [[f64; DOF]; DOF],
) -> [f64; DOF] {
    use Coordinate::*;
    let (th1, th2, th3, th4) = (0, 1, 2, 3);
    let (r1i, r4i, xi, yi) = (R1.index(), R4.index(), X1.index(), Y1.index());
    let (r1, r4) = (q[r1i], q[r4i]);
    let (r1d, r4d) = (qd[r1i], qd[r4i]);
    let w = [qd[0], qd[1], qd[2], qd[3]];
    let w2 = [w[0] * w[0], w[1] * w[1], w[2] * w[2], w[3] * w[3]];
    // First and second moments that depend on the leg lengths.
    let s1 = k.m0 * r1 + k.m1d1;
    let t11 = k.m0 * r1 * r1 + k.m1d1d1;
    let s4 = k.m4d4 + k.m5 * r4;
    let t44 = k.m4d4d4 + k.m5 * r4 * r4;
    let s = [s1, k.s2, k.s3, s4];
    let (c23, c24, c34) = (t.cos_diff(1, 2), t.cos_diff(1, 3), t.cos_diff(2, 3));
    // sin(th4 - th2), sin(th4 - th3), sin(th3 - th2).
    let (s42, s43, s32) = (t.sin_diff(3, 1), t.sin_diff(3, 2), t.sin_diff(2, 1));

    m[th1][th1] = t11;
    m[th2][th2] = k.t22;
    m[th3][th3] = k.t33;
    m[th4][th4] = t44;
    m[th2][th3] = k.r2 * k.s3 * c23;
    m[th2][th4] = k.r2 * s4 * c24;
    m[th3][th4] = k.r3 * s4 * c34;
    m[th2][r4i] = k.m5 * k.r2 * s42;
    m[th3][r4i] = k.m5 * k.r3 * s43;
    m[r1i][r1i] = k.m0;
    m[r4i][r4i] = k.m5;
    for i in 0..4 {
        m[i][xi] = -s[i] * t.s[i];
        m[i][yi] = s[i] * t.c[i];
    }
    m[r1i][xi] = k.m0 * t.c[0];
    m[r1i][yi] = k.m0 * t.s[0];
    m[r4i][xi] = k.m5 * t.c[3];
    m[r4i][yi] = k.m5 * t.s[3];
    m[xi][xi] = k.total_mass;
    m[yi][yi] = k.total_mass;
    for r in 0..DOF {
        for c in 0..r {
            m[r][c] = m[c][r];
        }
    }

    // Velocity products: F = sum_p m_p (Jdot qd)_p, projected on every column.
    let coriolis1 = 2.0 * k.m0 * r1d * w[0];
    let coriolis4 = 2.0 * k.m5 * r4d * w[3];
    let mut f = [0.0; 2];
    for i in 0..4 {
        f[0] -= s[i] * w2[i] * t.c[i];
        f[1] -= s[i] * w2[i] * t.s[i];
    }
    f[0] += -coriolis1 * t.s[0] - coriolis4 * t.s[3];
    f[1] += coriolis1 * t.c[0] + coriolis4 * t.c[3];
    let g = k.gravity;
    let mut h = [0.0; DOF];
    h[xi] = -f[0];
    h[yi] = -f[1] - k.total_mass * g;
    h[th1] = -r1 * coriolis1 - g * s1 * t.c[0];
    h[th2] = k.r2 * (k.s3 * w2[2] * s32 + s4 * w2[3] * s42 - coriolis4 * c24) - g * k.s2 * t.c[1];
    h[th3] = -k.r2 * k.s3 * w2[1] * s32 + k.r3 * s4 * w2[3] * s43
        - k.r3 * coriolis4 * c34
        - g * k.s3 * t.c[2];
    h[th4] = -s4 * (k.r2 * w2[1] * s42 + k.r3 * w2[2] * s43) - r4 * coriolis4 - g * s4 * t.c[3];
    h[r1i] = k.m0 * (r1 * w2[0] - g * t.s[0]);
    h[r4i] = k.m5 * (k.r2 * w2[1] * c24 + k.r3 * w2[2] * c34 + r4 * w2[3] - g * t.s[3]);
    h
}

/// Adds external forces on the rear and front toes (`J^T f`) to `h`.
pub fn add_toe_forces(
    k: &ChainConstants,
    q: &[f64; DOF],
    t: &Trig,
    forces: &[[f64; 2]; 2],
    h: &mut [f64; DOF],
) {
    use Coordinate::*;
    let (r1, r4) = (q[R1.index()], q[R4.index()]);
    let n = |i: usize, f: &[f64; 2]| -t.s[i] * f[0] + t.c[i] * f[1];
    let e = |i: usize, f: &[f64; 2]| t.c[i] * f[0] + t.s[i] * f[1];
    let [rear, front] = forces;
    h[X1.index()] += rear[0] + front[0];
    h[Y1.index()] += rear[1] + front[1];
    h[0] += r1 * n(0, rear);
    h[R1.index()] += e(0, rear);
    h[1] += k.r2 * n(1, front);
    h[2] += k.r3 * n(2, front);
    h[3] += r4 * n(3, front);
    h[R4.index()] += e(3, front);
}

/// A factorization of a matrix with the block-arrow structure of M (see
/// the module doc): the mass matrix, or the stage matrix `M + s C + s^2 K`
/// of the linearly implicit integrator, whose stiff springs keep it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArrowFactor {
    /// Diagonal of the rear-leg block (th1, r1), its reciprocal, and its
    /// coupling to (x, y).
    rear: [(f64, f64, f64); 2],
    rear_inverse: [f64; 2],
    /// Unit lower factor L of the dense block's `L D L^T`.
    l: [[f64; 4]; 4],
    /// `1 / D`.
    d_inverse: [f64; 4],
    /// The dense block's coupling to (x, y), solved: `K^-1 [B_x, B_y]`.
    coupling: [[f64; 2]; 4],
    /// The dense block's raw coupling `[B_x, B_y]`.
    border: [[f64; 2]; 4],
    /// Inverse of the 2x2 Schur complement on (x, y).
    schur_inverse: [[f64; 2]; 2],
}

const REAR: [usize; 2] = [Coordinate::Th1.index(), Coordinate::R1.index()];
const DENSE: [usize; 4] = [
    Coordinate::Th2.index(),
    Coordinate::Th3.index(),
    Coordinate::Th4.index(),
    Coordinate::R4.index(),
];
const XI: usize = Coordinate::X1.index();
const YI: usize = Coordinate::Y1.index();

/// The factored diagonal blocks: the rear block's pivots and the dense
/// block's `L D L^T`.
struct Pivots {
    rear: [(f64, f64, f64); 2],
    rear_inverse: [f64; 2],
    l: [[f64; 4]; 4],
    d_inverse: [f64; 4],
}

impl ArrowFactor {
    /// Factors `m`; `None` when it is not positive definite (or holds NaN).
    pub fn new(m: &[[f64; DOF]; DOF]) -> Option<ArrowFactor> {
        ArrowFactor::from_entries(|r, c| m[r][c])
    }

    /// [`ArrowFactor::new`] of the matrix whose entry `(r, c)` is
    /// `entry(r, c)`, asked only for the entries the arrow structure has
    /// (28 of 64): the stage matrix `M + s C + s^2 K`
    /// is built entry by entry here, where a whole one was built and then
    /// mostly not read.
    #[inline(always)]
    pub fn from_entries(entry: impl Fn(usize, usize) -> f64) -> Option<ArrowFactor> {
        let p = ArrowFactor::pivots(&entry)?;
        let border = ArrowFactor::border(&entry);
        let coupling = ldl_solve4_columns(&p.l, &p.d_inverse, border);
        ArrowFactor::complete(&entry, p, border, coupling)
    }

    /// Factors `m` and solves it for `b`, see [`solve`].
    fn factor_and_solve(m: &[[f64; DOF]; DOF], b: &[f64; DOF]) -> Option<[f64; DOF]> {
        let entry = |r: usize, c: usize| m[r][c];
        let p = ArrowFactor::pivots(&entry)?;
        let border = ArrowFactor::border(&entry);
        let columns = ldl_solve4_columns(
            &p.l,
            &p.d_inverse,
            core::array::from_fn(|i| [border[i][0], border[i][1], b[DENSE[i]]]),
        );
        let coupling = core::array::from_fn(|i| [columns[i][0], columns[i][1]]);
        let factor = ArrowFactor::complete(&entry, p, border, coupling)?;
        Some(factor.finish(b, core::array::from_fn(|i| columns[i][2])))
    }

    /// The rear block and the dense block's `L D L^T`; `None` at a pivot
    /// that is not positive.
    #[inline]
    fn pivots(m: &impl Fn(usize, usize) -> f64) -> Option<Pivots> {
        let mut rear = [(0.0, 0.0, 0.0); 2];
        let mut rear_inverse = [0.0; 2];
        for (k, &i) in REAR.iter().enumerate() {
            if !positive(m(i, i)) {
                return None;
            }
            rear[k] = (m(i, i), m(i, XI), m(i, YI));
            rear_inverse[k] = 1.0 / m(i, i);
        }
        let mut l = [[0.0; 4]; 4];
        // t[i][k] = L[i][k] D[k].
        let mut t = [[0.0; 4]; 4];
        let mut d_inverse = [0.0; 4];
        for j in 0..4 {
            let mut d = m(DENSE[j], DENSE[j]);
            for k in 0..j {
                d -= l[j][k] * t[j][k];
            }
            if !positive(d) {
                return None;
            }
            let di = 1.0 / d;
            d_inverse[j] = di;
            l[j][j] = 1.0;
            for i in j + 1..4 {
                let mut s = m(DENSE[i], DENSE[j]);
                for k in 0..j {
                    s -= t[i][k] * l[j][k];
                }
                t[i][j] = s;
                l[i][j] = s * di;
            }
        }
        Some(Pivots {
            rear,
            rear_inverse,
            l,
            d_inverse,
        })
    }

    /// The dense block's coupling to (x, y), `[B_x, B_y]`.
    #[inline]
    fn border(m: &impl Fn(usize, usize) -> f64) -> [[f64; 2]; 4] {
        core::array::from_fn(|i| [m(DENSE[i], XI), m(DENSE[i], YI)])
    }

    /// The factor from its blocks and the solved coupling: the Schur
    /// complement on (x, y); `None` when it is not positive definite.
    #[inline]
    fn complete(
        m: &impl Fn(usize, usize) -> f64,
        p: Pivots,
        border: [[f64; 2]; 4],
        coupling: [[f64; 2]; 4],
    ) -> Option<ArrowFactor> {
        let mut schur = [[m(XI, XI), m(XI, YI)], [m(YI, XI), m(YI, YI)]];
        for (k, &(_, bx, by)) in p.rear.iter().enumerate() {
            let r = p.rear_inverse[k];
            schur[0][0] -= bx * bx * r;
            schur[0][1] -= bx * by * r;
            schur[1][1] -= by * by * r;
        }
        for i in 0..4 {
            let (bx, by) = (border[i][0], border[i][1]);
            schur[0][0] -= bx * coupling[i][0];
            schur[0][1] -= bx * coupling[i][1];
            schur[1][1] -= by * coupling[i][1];
        }
        let det = schur[0][0] * schur[1][1] - schur[0][1] * schur[0][1];
        if !(positive(schur[0][0]) && positive(det)) {
            return None;
        }
        let inv = 1.0 / det;
        let schur_inverse = [
            [schur[1][1] * inv, -schur[0][1] * inv],
            [-schur[0][1] * inv, schur[0][0] * inv],
        ];
        Some(ArrowFactor {
            rear: p.rear,
            rear_inverse: p.rear_inverse,
            l: p.l,
            d_inverse: p.d_inverse,
            coupling,
            border,
            schur_inverse,
        })
    }

    /// Solves the factored system for `b`.
    pub fn solve(&self, b: &[f64; DOF]) -> [f64; DOF] {
        let dense = ldl_solve4(
            &self.l,
            &self.d_inverse,
            core::array::from_fn(|i| b[DENSE[i]]),
        );
        self.finish(b, dense)
    }

    /// The solve for `b` once the dense block is solved for its part of `b`.
    #[inline]
    fn finish(&self, b: &[f64; DOF], dense: [f64; 4]) -> [f64; DOF] {
        let mut rhs = [b[XI], b[YI]];
        let mut scaled = [0.0; 2];
        for (k, &(_, bx, by)) in self.rear.iter().enumerate() {
            let bi = b[REAR[k]] * self.rear_inverse[k];
            scaled[k] = bi;
            rhs[0] -= bx * bi;
            rhs[1] -= by * bi;
        }
        for i in 0..4 {
            rhs[0] -= self.border[i][0] * dense[i];
            rhs[1] -= self.border[i][1] * dense[i];
        }
        let s = &self.schur_inverse;
        let zx = s[0][0] * rhs[0] + s[0][1] * rhs[1];
        let zy = s[1][0] * rhs[0] + s[1][1] * rhs[1];
        let mut x = [0.0; DOF];
        x[XI] = zx;
        x[YI] = zy;
        for (k, &(_, bx, by)) in self.rear.iter().enumerate() {
            let r = self.rear_inverse[k];
            x[REAR[k]] = scaled[k] - (bx * zx + by * zy) * r;
        }
        for i in 0..4 {
            x[DENSE[i]] = dense[i] - self.coupling[i][0] * zx - self.coupling[i][1] * zy;
        }
        x
    }
}

/// True for a positive number (false for NaN): a pivot that factors.
fn positive(x: f64) -> bool {
    x > 0.0
}

/// `L D L^T x = b` for the dense block, `D` given as its reciprocals.
fn ldl_solve4(l: &[[f64; 4]; 4], d_inverse: &[f64; 4], mut v: [f64; 4]) -> [f64; 4] {
    for i in 0..4 {
        let mut s = v[i];
        for k in 0..i {
            s -= l[i][k] * v[k];
        }
        v[i] = s;
    }
    for i in 0..4 {
        v[i] *= d_inverse[i];
    }
    for i in (0..4).rev() {
        let mut s = v[i];
        for k in i + 1..4 {
            s -= l[k][i] * v[k];
        }
        v[i] = s;
    }
    v
}

/// [`ldl_solve4`] for `N` right-hand sides at once (the columns of `v`),
/// each with the operations of a solve of its own.
fn ldl_solve4_columns<const N: usize>(
    l: &[[f64; 4]; 4],
    d_inverse: &[f64; 4],
    mut v: [[f64; N]; 4],
) -> [[f64; N]; 4] {
    for i in 0..4 {
        for c in 0..N {
            let mut s = v[i][c];
            for k in 0..i {
                s -= l[i][k] * v[k][c];
            }
            v[i][c] = s;
        }
    }
    for i in 0..4 {
        for c in 0..N {
            v[i][c] *= d_inverse[i];
        }
    }
    for i in (0..4).rev() {
        for c in 0..N {
            let mut s = v[i][c];
            for k in i + 1..4 {
                s -= l[k][i] * v[k][c];
            }
            v[i][c] = s;
        }
    }
    v
}

/// Solves `M x = b` for the mass matrix of [`assemble`] by its block-arrow
/// structure (see the module doc). `None` when M is not positive definite
/// (or holds NaN).
///
/// The same numbers as `ArrowFactor::new(m)?.solve(b)`, with the dense
/// block's solve for `b` done alongside those for the couplings instead of
/// after the whole factorization: the three triangular solves are
/// independent chains, and interleaved they overlap where in sequence each
/// waited for the last.
pub fn solve(m: &[[f64; DOF]; DOF], b: &[f64; DOF]) -> Option<[f64; DOF]> {
    ArrowFactor::factor_and_solve(m, b)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A xorshift in [-1, 1): no dependency for a test.
    fn uniform(state: &mut u64) -> f64 {
        *state ^= *state << 13;
        *state ^= *state >> 7;
        *state ^= *state << 17;
        (*state >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }

    #[test]
    fn the_angle_addition_is_within_two_ulp_of_sin_cos_and_falls_back_beyond_its_range() {
        let mut state = 0x9E37_79B9_7F4A_7C15u64;
        let memo = TrigMemo::default();
        let mut worst: f64 = 0.0;
        for _ in 0..20_000 {
            let mut base = [0.0; DOF];
            for angle in base.iter_mut().take(4) {
                *angle = 4.0 * uniform(&mut state);
            }
            memo.trig(&base);
            let mut q = base;
            for angle in q.iter_mut().take(4) {
                *angle += NEAR_ANGLE * uniform(&mut state);
            }
            let (near, exact) = (memo.near(&q), Trig::new(&q));
            for i in 0..4 {
                // Two ulp of a value of magnitude up to one.
                let ulp = |x: f64| f64::EPSILON * x.abs().max(0.5);
                worst = worst
                    .max((near.s[i] - exact.s[i]).abs() / ulp(exact.s[i]))
                    .max((near.c[i] - exact.c[i]).abs() / ulp(exact.c[i]));
            }
        }
        assert!(worst <= 2.0, "{worst} ulp");
        // Beyond the range: exactly Trig::new, and the kept angles stay.
        let base = [0.3, -1.0, 0.2, -2.0, 0.0, 0.0, 0.0, 0.0];
        memo.trig(&base);
        let far = [0.3 + 2.0 * NEAR_ANGLE, -1.0, 0.2, -2.0, 0.0, 0.0, 0.0, 0.0];
        assert_eq!(memo.near(&far), Trig::new(&far));
        assert_eq!(memo.trig(&base), Trig::new(&base));
    }

    #[test]
    fn the_fused_solve_gives_the_factors_numbers_to_the_bit() {
        let constants = ChainConstants::new(&canid_shared::ModelParams::CANID);
        let mut state = 0x2545_F491_4F6C_DD1Du64;
        for _ in 0..2_000 {
            let mut q = [0.0; DOF];
            for (i, v) in q.iter_mut().enumerate() {
                *v = match i {
                    4 | 5 => 0.3 + 0.05 * uniform(&mut state),
                    _ => 3.0 * uniform(&mut state),
                };
            }
            let qd = [0.0; DOF];
            let mut m = [[0.0; DOF]; DOF];
            assemble(&constants, &q, &qd, &Trig::new(&q), &mut m);
            let b: [f64; DOF] = core::array::from_fn(|_| 10.0 * uniform(&mut state));
            let fused = solve(&m, &b).expect("M is positive definite");
            let factored = ArrowFactor::new(&m)
                .expect("M is positive definite")
                .solve(&b);
            assert_eq!(fused.map(f64::to_bits), factored.map(f64::to_bits));
        }
    }
}
