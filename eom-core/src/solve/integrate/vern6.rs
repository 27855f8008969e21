//! Verner's "most efficient" 6(5) pair with its order-5 continuous extension: the method for
//! runs whose steps are capped below what an eighth-order method would take.
//!
//! A sampled controller stops the integrator at every sample instant, so no step is longer than
//! the sample period. At 50 Hz that is a quarter of the step DOP853 takes at its tolerance on the
//! three-tank lander, and its twelve stages then buy accuracy nobody asked for. This pair has
//! nine stages, the ninth `f(t + h, x_new)` (first same as last), so a step costs eight
//! evaluations; its fifth-order embedded solution gives the error estimate, and one more stage
//! (at `t + h/2`) the continuous extension, evaluated only when a sample falls inside a step.
//!
//! Coefficients: J. H. Verner, *Numerically optimal Runge–Kutta pairs with interpolants*,
//! Numer. Algorithms 53 (2010), the "efficient" 6(5) pair published on his page at Simon Fraser
//! University. The tests check them against the 37 order conditions of order 6 (the embedded
//! pair's 17 of order 5, the extension's of order 5 at every θ) with the rooted trees, exactly
//! enough to see a mistyped digit.
//!
//! **Its floor.** The weights are large and cancel (`b₇ ≈ −176`, `b₈ ≈ 172` on nodes 5e-4 apart),
//! so the coefficients rounded to f64 break the order-2 and order-3 conditions by about 1e-11
//! (in 40-digit arithmetic they hold to 1e-35). That leaves an error floor near 1e-11 of the
//! solution per unit of time on a nonlinear orbit: tolerances below about 1e-12 buy nothing
//! with this pair, and DOP853 is the method for them.

use super::OdeSystem;
use super::SolveError;
use super::adaptive::{Scheme, error_norm};
use super::rows::{Terms, combine, row};

/// Verner 6(5): the step's nine stages and the extension's tenth, rows stored flat.
pub(crate) struct Vern6 {
    n: usize,
    /// Entries in the error norm.
    m: usize,
    /// The 10 stage derivatives, row `i` at `k[i n..(i + 1) n]`.
    k: Vec<f64>,
    /// The stage argument, later the error estimate.
    tmp: Vec<f64>,
    /// The 6 rows of the continuous extension's coefficients (powers θ¹ … θ⁶).
    q: Vec<f64>,
    h: f64,
}

/// Transcribed digit for digit from the published tables, hence the excess precision.
#[allow(clippy::excessive_precision, clippy::unreadable_literal)]
pub(crate) mod tableau {
    /// The nodes: stages 1–9 of the step (the ninth is `f(t + h, x_new)`), the tenth for the
    /// continuous extension.
    pub const C: [f64; 10] = [
        0.0,
        0.6e-1,
        0.9593333333333333333333333333333333333333e-1,
        0.1439,
        0.4973,
        0.9725,
        0.9995,
        1.0,
        1.0,
        0.5,
    ];
    /// The lower-triangular `A`, row `s` the stage-`s` combination (row 8 is `B`: FSAL).
    pub const A: [[f64; 9]; 10] = [
        [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [0.6e-1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [
            0.1923996296296296296296296296296296296296e-1,
            0.7669337037037037037037037037037037037037e-1,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
        ],
        [0.35975e-1, 0.0, 0.107925, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [
            1.318683415233148260919747276431735612861,
            0.0,
            -5.042058063628562225427761634715637693344,
            4.220674648395413964508014358283902080483,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
        ],
        [
            -41.87259166432751461803757780644346812905,
            0.0,
            159.4325621631374917700365669070346830453,
            -122.1192135650100309202516203389242140663,
            5.531743066200053768252631238332999150076,
            0.0,
            0.0,
            0.0,
            0.0,
        ],
        [
            -54.43015693531650433250642051294142461271,
            0.0,
            207.0672513650184644273657173866509835987,
            -158.6108137845899991828742424365058599469,
            6.991816585950242321992597280791793907096,
            -0.1859723106220323397765171799549294623692e-1,
            0.0,
            0.0,
            0.0,
        ],
        [
            -54.66374178728197680241215648050386959351,
            0.0,
            207.9528062553893734515824816699834244238,
            -159.2889574744995071508959805871426654216,
            7.018743740796944434698170760964252490817,
            -0.1833878590504572306472782005141738268361e-1,
            -0.5119484997882099077875432497245168395840e-3,
            0.0,
            0.0,
        ],
        [
            0.3438957868357036009278820124728322386520e-1,
            0.0,
            0.0,
            0.2582624555633503404659558098586120858767,
            0.4209371189673537150642551514069801967032,
            4.405396469669310170148836816197095664891,
            -176.4831190242986576151740942499002125029,
            172.3641334014150730294022582711902413315,
            0.0,
        ],
        [
            0.1652415901357280684383619367363197852645e-1,
            0.0,
            0.0,
            0.3053128187514178931377105638345583032476,
            0.2071200938201978848991082158995582390341,
            -1.293879140655123187129665774327355723229,
            57.11988411588149149650780257779402737914,
            -55.87979207510932290773937033203265749155,
            0.2483002829776601348057855515823731483430e-1,
        ],
    ];
    /// The sixth-order weights (= row 8 of `A`).
    pub const B: [f64; 9] = [
        0.3438957868357036009278820124728322386520e-1,
        0.0,
        0.0,
        0.2582624555633503404659558098586120858767,
        0.4209371189673537150642551514069801967032,
        4.405396469669310170148836816197095664891,
        -176.4831190242986576151740942499002125029,
        172.3641334014150730294022582711902413315,
        0.0,
    ];
    /// The fifth-order weights minus the sixth-order ones: the error estimate's combination.
    pub const E: [f64; 9] = [
        0.01471009780025453721628034803242903449959,
        0.0,
        0.0,
        -0.03315123261169792512581627780462455292820,
        0.04853110633560248887893970109775854455210,
        -3.598817244670423399385420635297573866747,
        176.4831190242986576151740942499002125029,
        -172.9712528905928690091695534177158630437,
        0.05686113944047569241147603178766138153594,
    ];
    /// The continuous extension's weights `b_i(θ) = Σ_k P[i][k] θ^(k+1)` over the ten stages.
    pub const P: [[f64; 6]; 10] = [
        [
            1.0,
            -5.308169607103576297743491917539437544903,
            10.18168044895868030520877351032733768603,
            -7.520036991611714828300683961994073691563,
            0.9340485368631160925057442706475838478288,
            0.7468671915770650884224462998058729264688,
        ],
        [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [
            0.0,
            6.272050253212501244827865529084399503479,
            -16.02618147467745958442607061022576892601,
            12.84435632451961742214954703737612797249,
            -1.148794504476759027536609501260874665600,
            -1.683168143014549714548776645115271798480,
        ],
        [
            0.0,
            6.876491702846304590450466371720363234704,
            -24.63576726084633318864583120149461053641,
            33.21078648379717088772133447477731248517,
            -17.49461528263643828092150992351036511970,
            2.464041475806649706459795429914280132942,
        ],
        [
            0.0,
            -35.54445171059960218765875699270358093032,
            165.7016170190242105108446269288474846144,
            -385.4635395491142731464726480659809841649,
            442.4324137015701845319394642134164121973,
            -182.7206429912112095385038492673822360516,
        ],
        [
            0.0,
            1918.654856698011449175045220651610014945,
            -9268.121508966042500195164712930044037430,
            20858.33702877255011893787944928058522511,
            -22645.82767158481047968149020787687967272,
            8960.474176055992754148556156624828257597,
        ],
        [
            0.0,
            -1883.069802132718312960582779305006646556,
            9101.025187200633795903395040749471730528,
            -20473.18855195953591834830509979123557878,
            22209.76555125653413900516974418122400018,
            -8782.168250963498630570274647563263264047,
        ],
        [
            0.0,
            0.1190247963512364356614756628348873476063,
            -0.1250269670503937512118264468821359362429,
            1.779956919394999075328101026471971070697,
            -4.660932123043762639666625363637083723091,
            2.886977374347920879888875121212361241030,
        ],
        [0.0, -8.0, 32.0, -40.0, 16.0, 0.0],
    ];
}

/// The nonzero terms `(a, i)` of `coefficients`, each scaled by `scale`.
fn terms(coefficients: &[f64], scale: f64) -> Terms {
    coefficients
        .iter()
        .enumerate()
        .filter(|&(_, &a)| a != 0.0)
        .map(|(i, &a)| (scale * a, i))
        .collect()
}

impl Vern6 {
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
        let terms = terms(&tableau::A[s][..s], h);
        combine(&mut self.tmp[..m], Some(x), terms.as_slice(), done, n);
        system.rhs(t + tableau::C[s] * h, &self.tmp, &mut rest[..n])
    }
}

impl Scheme for Vern6 {
    const ESTIMATOR_ORDER: f64 = 5.0;

    fn new(n: usize, m: usize) -> Self {
        Vern6 {
            n,
            m,
            k: vec![0.0; 10 * n],
            tmp: vec![0.0; n],
            q: vec![0.0; 6 * n],
            h: 0.0,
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
        let (n, m) = (self.n, self.m);
        self.k[..n].copy_from_slice(f0);
        // The parameters past the dynamic part stay as they are over the step.
        self.tmp[m..].copy_from_slice(&x[m..]);
        x_new[m..].copy_from_slice(&x[m..]);
        for s in 1..8 {
            self.stage(system, s, t, h, x)?;
        }
        let weights = terms(&tableau::B, h);
        combine(&mut x_new[..m], Some(x), weights.as_slice(), &self.k, n);
        system.rhs(t + h, x_new, f_new)?;
        *evaluations += 8;
        self.k[8 * n..9 * n].copy_from_slice(f_new);
        let mut e = std::mem::take(&mut self.tmp);
        let estimate = terms(&tableau::E, h);
        combine(&mut e[..m], None, estimate.as_slice(), &self.k, n);
        let norm = error_norm(&e[..m], 1.0, (x, x_new), rtol, atol);
        self.tmp = e;
        Ok(norm)
    }

    fn prepare_dense<S: OdeSystem>(
        &mut self,
        system: &mut S,
        t: f64,
        h: f64,
        x: &[f64],
        _x_new: &[f64],
        _f0: &[f64],
        _f_new: &[f64],
        evaluations: &mut u64,
    ) -> Result<(), SolveError> {
        // K[8] holds f_new already; the tenth stage uses it.
        self.stage(system, 9, t, h, x)?;
        *evaluations += 1;
        self.h = h;
        let (n, m) = (self.n, self.m);
        let mut q = std::mem::take(&mut self.q);
        for (power, qc) in q.chunks_exact_mut(n).enumerate() {
            let column: [f64; 10] = std::array::from_fn(|i| tableau::P[i][power]);
            let terms = terms(&column, 1.0);
            combine(&mut qc[..m], None, terms.as_slice(), &self.k, n);
        }
        self.q = q;
        Ok(())
    }

    fn interpolate(&self, theta: f64, x: &[f64], out: &mut [f64]) {
        let (n, m) = (self.n, self.m);
        let q: [&[f64]; 6] = std::array::from_fn(|c| row(&self.q, n, c));
        for j in 0..m {
            // Horner in θ: Σ_k q_k θ^(k+1).
            let mut y = q[5][j];
            for qc in q[..5].iter().rev() {
                y = y * theta + qc[j];
            }
            out[j] = x[j] + self.h * theta * y;
        }
        out[m..n].copy_from_slice(&x[m..n]);
    }
}
