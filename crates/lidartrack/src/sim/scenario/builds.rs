//! Body builds of real adults: height, shoulder width and chest depth drawn from published
//! anthropometric summary statistics, seeded.
//!
//! In: a [`Population`] and a random stream. Out: a [`Build`] (metres), the three numbers the
//! body model ([`super::body::Body`]) needs. The simulator's people are otherwise identical in
//! shape, so how much their builds differ is what decides whether a geometric model can tell
//! them apart: the spread must be that of real people, not a designer's choice.
//!
//! Source: the 2012 Anthropometric Survey of U.S. Army Personnel, ANSUR II (C. C. Gordon et al.,
//! *2012 Anthropometric Survey of U.S. Army Personnel: Methods and Summary Statistics*,
//! NATICK/TR-15/007, 2014; public data files `ANSUR_II_MALE_Public.csv`, 4,082 men, and
//! `ANSUR_II_FEMALE_Public.csv`, 1,986 women). Mean ± standard deviation, millimetres:
//!
//! | measure (body model field) | men | women |
//! |---|---|---|
//! | stature (`height_m`) | 1756.2 ± 68.6 | 1628.6 ± 64.0 |
//! | bideltoid breadth (`width_m`: the widest horizontal breadth, over the deltoids) | 510.4 ± 32.5 | 450 ± 30 |
//! | chest depth (`depth_m`) | 253.8 ± 26.2 | 240 ± 23 |
//!
//! The men's three rows and the women's stature are the sample statistics of the public files
//! (as computed from them by third parties, cross-checked between two such computations for
//! stature); the women's breadth and depth are rounded values of the survey's published
//! female summary, which could not be re-checked against the file here (see
//! `docs/real-motion.md`). The survey gives marginal statistics; how the three co-vary is this
//! module's assumption, stated so it can be changed: correlation 0.35 between stature and
//! breadth, 0.25 between stature and depth, 0.6 between breadth and depth (a heavier build is
//! both broader and deeper). Each standard score is truncated at ±2.5 (by redrawing), so no
//! 2.3 m or 1.4 m adult appears by chance. ANSUR II measures soldiers, who are fitter than a
//! street crowd; the spread, which is what matters here, is close to that of national surveys.

use rand::Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

/// Height, shoulder width and chest depth of one person, metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Build {
    /// Standing height (stature), metres.
    pub height_m: f64,
    /// Shoulder width (bideltoid breadth), metres.
    pub width_m: f64,
    /// Chest depth, metres.
    pub depth_m: f64,
    /// Drawn from the women's statistics.
    pub female: bool,
}

/// Whose sizes a build is drawn from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Population {
    /// ANSUR II, half men, half women (each person's sex drawn with probability 1/2).
    #[default]
    Ansur2,
    /// ANSUR II men only.
    Ansur2Men,
    /// ANSUR II women only.
    Ansur2Women,
}

/// `(mean, sd)` in metres of stature, bideltoid breadth and chest depth.
struct Sizes {
    stature: (f64, f64),
    breadth: (f64, f64),
    depth: (f64, f64),
}

const MEN: Sizes = Sizes {
    stature: (1.7562, 0.0686),
    breadth: (0.5104, 0.0325),
    depth: (0.2538, 0.0262),
};

const WOMEN: Sizes = Sizes {
    stature: (1.6286, 0.0640),
    breadth: (0.450, 0.030),
    depth: (0.240, 0.023),
};

/// Lower Cholesky factor of the assumed correlation matrix of (stature, breadth, depth):
/// `[[1, .35, .25], [.35, 1, .6], [.25, .6, 1]]`.
const CHOLESKY: [[f64; 3]; 3] = [
    [1.0, 0.0, 0.0],
    [0.35, 0.936_749_699_759_759_7, 0.0],
    [0.25, 0.547_104_525_500_714_3, 0.798_859_586_020_370_9],
];

/// A standard normal draw truncated to ±2.5 by redrawing.
fn truncated_normal(rng: &mut impl Rng) -> f64 {
    loop {
        let z: f64 = rng.sample(StandardNormal);
        if z.abs() <= 2.5 {
            return z;
        }
    }
}

impl Population {
    /// Draws one build.
    pub fn draw(self, rng: &mut impl Rng) -> Build {
        let female = match self {
            Population::Ansur2 => rng.gen_bool(0.5),
            Population::Ansur2Men => false,
            Population::Ansur2Women => true,
        };
        let s = if female { &WOMEN } else { &MEN };
        let e = [
            truncated_normal(rng),
            truncated_normal(rng),
            truncated_normal(rng),
        ];
        let z = |row: usize| (0..3).map(|k| CHOLESKY[row][k] * e[k]).sum::<f64>();
        // The correlated scores are not re-truncated: each is a combination of truncated ones,
        // so at most 2.5·Σ|L_row| ≈ 3.3 standard deviations.
        Build {
            height_m: s.stature.0 + s.stature.1 * z(0),
            width_m: s.breadth.0 + s.breadth.1 * z(1),
            depth_m: s.depth.0 + s.depth.1 * z(2),
            female,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn cholesky_reproduces_the_assumed_correlations() {
        let c = |a: usize, b: usize| (0..3).map(|k| CHOLESKY[a][k] * CHOLESKY[b][k]).sum::<f64>();
        for (a, b, want) in [
            (0, 0, 1.0),
            (1, 1, 1.0),
            (2, 2, 1.0),
            (0, 1, 0.35),
            (0, 2, 0.25),
            (1, 2, 0.6),
        ] {
            assert!((c(a, b) - want).abs() < 1e-12, "{a}{b}: {}", c(a, b));
        }
    }

    #[test]
    fn draws_follow_the_survey_statistics() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let men: Vec<Build> = (0..20_000)
            .map(|_| Population::Ansur2Men.draw(&mut rng))
            .collect();
        let mean = |f: &dyn Fn(&Build) -> f64| men.iter().map(f).sum::<f64>() / men.len() as f64;
        let h = mean(&|b| b.height_m);
        let sd = (mean(&|b| (b.height_m - h).powi(2))).sqrt();
        assert!((h - 1.7562).abs() < 0.002, "{h}");
        // Truncation at ±2.5 σ removes 1.2 % of the mass and shrinks the sd by about 3 %.
        assert!((sd / 0.0686 - 0.97).abs() < 0.02, "{sd}");
        assert!((mean(&|b| b.width_m) - 0.5104).abs() < 0.002);
        assert!(men
            .iter()
            .all(|b| !b.female && b.height_m > 1.5 && b.height_m < 2.0));
        let mixed = (0..2000)
            .filter(|_| Population::Ansur2.draw(&mut rng).female)
            .count();
        assert!((900..1100).contains(&mixed), "{mixed}");
    }
}
