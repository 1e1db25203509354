//! Statistics of a Monte Carlo ensemble at many points (outputs × times):
//! each batch of samples reduces to its count, means and sums of squared
//! deviations, and batches combine exactly, so the result does not depend
//! on how the samples were split into batches or where each batch ran.

/// Sample statistics of an ensemble, per point.
#[derive(Debug, Clone, PartialEq)]
pub struct Ensemble {
    /// Samples counted.
    pub count: f64,
    pub mean: Vec<f64>,
    /// Sums of squared deviations from `mean`.
    pub m2: Vec<f64>,
}

impl Ensemble {
    /// No samples yet at `points` points.
    pub fn empty(points: usize) -> Self {
        Ensemble {
            count: 0.0,
            mean: vec![0.0; points],
            m2: vec![0.0; points],
        }
    }

    /// Adds a disjoint batch's statistics, exactly (Chan, Golub & LeVeque's
    /// pairwise update of Welford's running moments).
    pub fn merge(&mut self, batch: &Ensemble) {
        let (count, nb) = (self.count, batch.count);
        let total = count + nb;
        for i in 0..self.mean.len() {
            let delta = batch.mean[i] - self.mean[i];
            self.mean[i] += delta * nb / total;
            self.m2[i] += batch.m2[i] + delta * delta * count * nb / total;
        }
        self.count = total;
    }

    /// The sample standard deviation at every point.
    pub fn sd(&self) -> Vec<f64> {
        self.m2
            .iter()
            .map(|x| (x / (self.count - 1.0)).sqrt())
            .collect()
    }
}

/// The mean and the sum of squared deviations from it of one point's samples.
pub fn moments(samples: &[f64]) -> (f64, f64) {
    let m = samples.iter().sum::<f64>() / samples.len() as f64;
    (m, samples.iter().map(|x| (x - m) * (x - m)).sum())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Batches merged in order give the moments of all samples at once.
    #[test]
    fn merged_batches_give_the_whole_ensembles_moments() {
        let samples: Vec<f64> = (0..20).map(|i| ((i * 7) % 11) as f64 * 0.3 - 1.0).collect();
        let mut all = Ensemble::empty(1);
        for batch in samples.chunks(6) {
            let (mean, m2) = moments(batch);
            all.merge(&Ensemble {
                count: batch.len() as f64,
                mean: vec![mean],
                m2: vec![m2],
            });
        }
        let (mean, m2) = moments(&samples);
        assert_eq!(all.count, 20.0);
        assert!((all.mean[0] - mean).abs() < 1e-14);
        assert!((all.m2[0] - m2).abs() < 1e-12);
        assert!((all.sd()[0] - (m2 / 19.0).sqrt()).abs() < 1e-14);
    }
}
