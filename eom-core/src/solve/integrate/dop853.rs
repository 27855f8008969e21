//! DOP853, Dormand–Prince 8(5,3), with its order-7 continuous extension (Hairer's `dop853.f`).

use super::OdeSystem;
use super::SolveError;
use super::adaptive::Scheme;
use super::rows::{Terms, combine, row};

/// DOP853: Dormand–Prince 8(5,3).
///
/// Rows are stored flat (row `i` of `k` is `k[i n..(i + 1) n]`) and every combination of rows is
/// one pass of [`combine`] over the components. Each state component still sums its terms in the
/// tableau's order, so results are bit-identical to the component-by-component form.
pub(crate) struct Dop853 {
    n: usize,
    /// Entries in the error norm.
    m: usize,
    /// The 16 stage derivatives.
    k: Vec<f64>,
    /// The stage argument, later the fifth-order error.
    tmp: Vec<f64>,
    /// The third-order error.
    err3: Vec<f64>,
    /// The 7 rows of the continuous extension's coefficients.
    f: Vec<f64>,
}

/// Transcribed digit for digit from the published tables, hence the excess precision.
#[allow(clippy::excessive_precision, clippy::unreadable_literal)]
pub(super) mod dop853_tableau {
    pub const C: [f64; 16] = [
        0.0,
        0.526001519587677318785587544488e-01,
        0.789002279381515978178381316732e-01,
        0.118350341907227396726757197510,
        0.281649658092772603273242802490,
        0.333333333333333333333333333333,
        0.25,
        0.307692307692307692307692307692,
        0.651282051282051282051282051282,
        0.6,
        0.857142857142857142857142857142,
        1.0,
        1.0,
        0.1,
        0.2,
        0.777777777777777777777777777778,
    ];
    /// Sparse lower-triangular A: (row, col, value).
    pub const A: &[(usize, usize, f64)] = &[
        (1, 0, 5.26001519587677318785587544488e-2),
        (2, 0, 1.97250569845378994544595329183e-2),
        (2, 1, 5.91751709536136983633785987549e-2),
        (3, 0, 2.95875854768068491816892993775e-2),
        (3, 2, 8.87627564304205475450678981324e-2),
        (4, 0, 2.41365134159266685502369798665e-1),
        (4, 2, -8.84549479328286085344864962717e-1),
        (4, 3, 9.24834003261792003115737966543e-1),
        (5, 0, 3.7037037037037037037037037037e-2),
        (5, 3, 1.70828608729473871279604482173e-1),
        (5, 4, 1.25467687566822425016691814123e-1),
        (6, 0, 3.7109375e-2),
        (6, 3, 1.70252211019544039314978060272e-1),
        (6, 4, 6.02165389804559606850219397283e-2),
        (6, 5, -1.7578125e-2),
        (7, 0, 3.70920001185047927108779319836e-2),
        (7, 3, 1.70383925712239993810214054705e-1),
        (7, 4, 1.07262030446373284651809199168e-1),
        (7, 5, -1.53194377486244017527936158236e-2),
        (7, 6, 8.27378916381402288758473766002e-3),
        (8, 0, 6.24110958716075717114429577812e-1),
        (8, 3, -3.36089262944694129406857109825),
        (8, 4, -8.68219346841726006818189891453e-1),
        (8, 5, 2.75920996994467083049415600797e1),
        (8, 6, 2.01540675504778934086186788979e1),
        (8, 7, -4.34898841810699588477366255144e1),
        (9, 0, 4.77662536438264365890433908527e-1),
        (9, 3, -2.48811461997166764192642586468),
        (9, 4, -5.90290826836842996371446475743e-1),
        (9, 5, 2.12300514481811942347288949897e1),
        (9, 6, 1.52792336328824235832596922938e1),
        (9, 7, -3.32882109689848629194453265587e1),
        (9, 8, -2.03312017085086261358222928593e-2),
        (10, 0, -9.3714243008598732571704021658e-1),
        (10, 3, 5.18637242884406370830023853209),
        (10, 4, 1.09143734899672957818500254654),
        (10, 5, -8.14978701074692612513997267357),
        (10, 6, -1.85200656599969598641566180701e1),
        (10, 7, 2.27394870993505042818970056734e1),
        (10, 8, 2.49360555267965238987089396762),
        (10, 9, -3.0467644718982195003823669022),
        (11, 0, 2.27331014751653820792359768449),
        (11, 3, -1.05344954667372501984066689879e1),
        (11, 4, -2.00087205822486249909675718444),
        (11, 5, -1.79589318631187989172765950534e1),
        (11, 6, 2.79488845294199600508499808837e1),
        (11, 7, -2.85899827713502369474065508674),
        (11, 8, -8.87285693353062954433549289258),
        (11, 9, 1.23605671757943030647266201528e1),
        (11, 10, 6.43392746015763530355970484046e-1),
        (12, 0, 5.42937341165687622380535766363e-2),
        (12, 5, 4.45031289275240888144113950566),
        (12, 6, 1.89151789931450038304281599044),
        (12, 7, -5.8012039600105847814672114227),
        (12, 8, 3.1116436695781989440891606237e-1),
        (12, 9, -1.52160949662516078556178806805e-1),
        (12, 10, 2.01365400804030348374776537501e-1),
        (12, 11, 4.47106157277725905176885569043e-2),
        (13, 0, 5.61675022830479523392909219681e-2),
        (13, 6, 2.53500210216624811088794765333e-1),
        (13, 7, -2.46239037470802489917441475441e-1),
        (13, 8, -1.24191423263816360469010140626e-1),
        (13, 9, 1.5329179827876569731206322685e-1),
        (13, 10, 8.20105229563468988491666602057e-3),
        (13, 11, 7.56789766054569976138603589584e-3),
        (13, 12, -8.298e-3),
        (14, 0, 3.18346481635021405060768473261e-2),
        (14, 5, 2.83009096723667755288322961402e-2),
        (14, 6, 5.35419883074385676223797384372e-2),
        (14, 7, -5.49237485713909884646569340306e-2),
        (14, 10, -1.08347328697249322858509316994e-4),
        (14, 11, 3.82571090835658412954920192323e-4),
        (14, 12, -3.40465008687404560802977114492e-4),
        (14, 13, 1.41312443674632500278074618366e-1),
        (15, 0, -4.28896301583791923408573538692e-1),
        (15, 5, -4.69762141536116384314449447206),
        (15, 6, 7.68342119606259904184240953878),
        (15, 7, 4.06898981839711007970213554331),
        (15, 8, 3.56727187455281109270669543021e-1),
        (15, 12, -1.39902416515901462129418009734e-3),
        (15, 13, 2.9475147891527723389556272149),
        (15, 14, -9.15095847217987001081870187138),
    ];
    /// The weights B are row 12 of A.
    pub const E5: [(usize, f64); 8] = [
        (0, 0.1312004499419488073250102996e-1),
        (5, -0.1225156446376204440720569753e1),
        (6, -0.4957589496572501915214079952),
        (7, 0.1664377182454986536961530415e1),
        (8, -0.3503288487499736816886487290),
        (9, 0.3341791187130174790297318841),
        (10, 0.8192320648511571246570742613e-1),
        (11, -0.2235530786388629525884427845e-1),
    ];
    /// E3 = B minus these.
    pub const E3_SHIFT: [(usize, f64); 3] = [
        (0, 0.244094488188976377952755905512),
        (8, 0.733846688281611857341361741547),
        (11, 0.220588235294117647058823529412e-1),
    ];
    pub const D: [[(usize, f64); 12]; 4] = [
        [
            (0, -0.84289382761090128651353491142e1),
            (5, 0.56671495351937776962531783590),
            (6, -0.30689499459498916912797304727e1),
            (7, 0.23846676565120698287728149680e1),
            (8, 0.21170345824450282767155149946e1),
            (9, -0.87139158377797299206789907490),
            (10, 0.22404374302607882758541771650e1),
            (11, 0.63157877876946881815570249290),
            (12, -0.88990336451333310820698117400e-1),
            (13, 0.18148505520854727256656404962e2),
            (14, -0.91946323924783554000451984436e1),
            (15, -0.44360363875948939664310572000e1),
        ],
        [
            (0, 0.10427508642579134603413151009e2),
            (5, 0.24228349177525818288430175319e3),
            (6, 0.16520045171727028198505394887e3),
            (7, -0.37454675472269020279518312152e3),
            (8, -0.22113666853125306036270938578e2),
            (9, 0.77334326684722638389603898808e1),
            (10, -0.30674084731089398182061213626e2),
            (11, -0.93321305264302278729567221706e1),
            (12, 0.15697238121770843886131091075e2),
            (13, -0.31139403219565177677282850411e2),
            (14, -0.93529243588444783865713862664e1),
            (15, 0.35816841486394083752465898540e2),
        ],
        [
            (0, 0.19985053242002433820987653617e2),
            (5, -0.38703730874935176555105901742e3),
            (6, -0.18917813819516756882830838328e3),
            (7, 0.52780815920542364900561016686e3),
            (8, -0.11573902539959630126141871134e2),
            (9, 0.68812326946963000169666922661e1),
            (10, -0.10006050966910838403183860980e1),
            (11, 0.77771377980534432092869265740),
            (12, -0.27782057523535084065932004339e1),
            (13, -0.60196695231264120758267380846e2),
            (14, 0.84320405506677161018159903784e2),
            (15, 0.11992291136182789328035130030e2),
        ],
        [
            (0, -0.25693933462703749003312586129e2),
            (5, -0.15418974869023643374053993627e3),
            (6, -0.23152937917604549567536039109e3),
            (7, 0.35763911791061412378285349910e3),
            (8, 0.93405324183624310003907691704e2),
            (9, -0.37458323136451633156875139351e2),
            (10, 0.10409964950896230045147246184e3),
            (11, 0.29840293426660503123344363579e2),
            (12, -0.43533456590011143754432175058e2),
            (13, 0.96324553959188282948394950600e2),
            (14, -0.39177261675615439165231486172e2),
            (15, -0.14972683625798562581422125276e3),
        ],
    ];
}

/// Where each row of the sparse `A` starts (the table is sorted by row).
const DOP853_ROW_START: [usize; 17] = {
    let a = dop853_tableau::A;
    let mut starts = [a.len(); 17];
    let mut i = a.len();
    while i > 0 {
        i -= 1;
        starts[a[i].0] = i;
    }
    // Row 0 (the first stage, f(t, x)) has no entries and is never asked for; every other row
    // has at least one, so each start is followed by the next row's.
    starts
};

/// The nonzero entries `(row, column, a)` of row `s` of the DOP853 `A`.
fn dop853_row(s: usize) -> &'static [(usize, usize, f64)] {
    &dop853_tableau::A[DOP853_ROW_START[s]..DOP853_ROW_START[s + 1]]
}

impl Dop853 {
    /// Stage `s` from rows `0..s` of K: `tmp = x + h Σ a_si K_i`, then `K_s = f(t + c_s h, tmp)`.
    fn stage<S: OdeSystem>(
        &mut self,
        system: &mut S,
        s: usize,
        t: f64,
        h: f64,
        x: &[f64],
    ) -> Result<(), SolveError> {
        let (n, m) = (self.n, self.m);
        let (done, rest) = self.k.split_at_mut(s * n);
        let terms: Terms = dop853_row(s)
            .iter()
            .map(|&(_, col, a)| (h * a, col))
            .collect();
        combine(&mut self.tmp[..m], Some(x), terms.as_slice(), done, n);
        system.rhs(t + dop853_tableau::C[s] * h, &self.tmp, &mut rest[..n])
    }
}

impl Scheme for Dop853 {
    const ESTIMATOR_ORDER: f64 = 7.0;

    fn new(n: usize, m: usize) -> Self {
        Dop853 {
            n,
            m,
            k: vec![0.0; 16 * n],
            tmp: vec![0.0; n],
            err3: vec![0.0; n],
            f: vec![0.0; 7 * n],
        }
    }

    fn step<S: OdeSystem>(
        &mut self,
        system: &mut S,
        t: f64,
        h: f64,
        x: &[f64],
        f0: &[f64],
        x_new: &mut [f64],
        f_new: &mut [f64],
        rtol: f64,
        atol: f64,
        evaluations: &mut u64,
    ) -> Result<f64, SolveError> {
        use dop853_tableau::{E3_SHIFT, E5};
        let (n, m) = (self.n, self.m);
        self.k[..n].copy_from_slice(f0);
        // The parameters past the dynamic part stay as they are over the step.
        self.tmp[m..].copy_from_slice(&x[m..]);
        x_new[m..].copy_from_slice(&x[m..]);
        for s in 1..12 {
            self.stage(system, s, t, h, x)?;
        }
        // x_new = x + h Σ b_i K_i with b = row 12 of A.
        let weights: Terms = dop853_row(12)
            .iter()
            .map(|&(_, col, b)| (h * b, col))
            .collect();
        combine(&mut x_new[..m], Some(x), weights.as_slice(), &self.k, n);
        system.rhs(t + h, x_new, f_new)?;
        *evaluations += 12;
        self.k[12 * n..13 * n].copy_from_slice(f_new);
        // The fifth- and third-order error estimates, component by component.
        let (mut e5, mut e3) = (
            std::mem::take(&mut self.tmp),
            std::mem::take(&mut self.err3),
        );
        let terms5: Terms = E5.iter().map(|&(i, c)| (c, i)).collect();
        combine(&mut e5[..m], None, terms5.as_slice(), &self.k, n);
        let terms3: Terms = dop853_row(12)
            .iter()
            .map(|&(_, col, b)| (b, col))
            .chain(E3_SHIFT.iter().map(|&(i, c)| (-c, i)))
            .collect();
        combine(&mut e3[..m], None, terms3.as_slice(), &self.k, n);
        let (mut err5, mut err3) = (0.0, 0.0);
        for j in 0..m {
            let scale = atol + x[j].abs().max(x_new[j].abs()) * rtol;
            err5 += (e5[j] / scale).powi(2);
            err3 += (e3[j] / scale).powi(2);
        }
        (self.tmp, self.err3) = (e5, e3);
        if err5 == 0.0 && err3 == 0.0 {
            return Ok(0.0);
        }
        let denominator = err5 + 0.01 * err3;
        Ok(h.abs() * err5 / (denominator * self.m as f64).sqrt())
    }

    fn prepare_dense<S: OdeSystem>(
        &mut self,
        system: &mut S,
        t: f64,
        h: f64,
        x: &[f64],
        x_new: &[f64],
        f0: &[f64],
        f_new: &[f64],
        evaluations: &mut u64,
    ) -> Result<(), SolveError> {
        use dop853_tableau::D;
        // K[12] holds f_new already; the three extra stages use it.
        for s in 13..16 {
            self.stage(system, s, t, h, x)?;
        }
        *evaluations += 3;
        let (n, m) = (self.n, self.m);
        let mut f = std::mem::take(&mut self.f);
        let (head, tail) = f.split_at_mut(3 * n);
        for j in 0..m {
            let dy = x_new[j] - x[j];
            head[j] = dy;
            head[n + j] = h * f0[j] - dy;
            head[2 * n + j] = 2.0 * dy - h * (f_new[j] + f0[j]);
        }
        for (r, coefficients) in D.iter().enumerate() {
            let acc = &mut tail[r * n..r * n + m];
            let terms: Terms = coefficients.iter().map(|&(i, d)| (d, i)).collect();
            combine(acc, None, terms.as_slice(), &self.k, n);
            for a in acc.iter_mut() {
                *a *= h;
            }
        }
        self.f = f;
        Ok(())
    }

    fn interpolate(&self, theta: f64, x: &[f64], out: &mut [f64]) {
        let n = self.n;
        let s = 1.0 - theta;
        let f = |i| row(&self.f, n, i);
        let (f0, f1, f2, f3, f4, f5, f6) = (f(0), f(1), f(2), f(3), f(4), f(5), f(6));
        let m = self.m;
        for j in 0..m {
            // Horner form of Hairer's contd8: alternating factors θ and 1 − θ.
            let mut y = 0.0;
            y += f6[j];
            y *= theta;
            y += f5[j];
            y *= s;
            y += f4[j];
            y *= theta;
            y += f3[j];
            y *= s;
            y += f2[j];
            y *= theta;
            y += f1[j];
            y *= s;
            y += f0[j];
            y *= theta;
            out[j] = x[j] + y;
        }
        out[m..n].copy_from_slice(&x[m..n]);
    }
}
