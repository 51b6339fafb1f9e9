//! The automatic detection threshold: Otsu's, raised to a noise floor above
//! the background.
//!
//! # Otsu
//!
//! Otsu's threshold t maximises the between-class variance
//! w₀(t)·w₁(t)·(μ₀(t) − μ₁(t))² of a histogram (N. Otsu, IEEE SMC 1979).
//! It is taken on about 64k samples (every k-th sample of every k-th row)
//! in 256 bins (16-bit images are binned by their top 8 bits).
//!
//! # Why a noise floor
//!
//! Otsu's criterion assumes two classes of comparable weight. Targets cover
//! a few per cent of a frame; when the background's noise is wide next to
//! the targets' contrast (dim targets, σ_n of 5–8 gray levels against a
//! contrast of 50), splitting the background's own Gaussian gives the
//! larger between-class variance and t lands *inside* the noise: on such an
//! 800x600 image t was 44 over a background of 40 (σ_n 8), 30 % of the
//! pixels were "foreground" and every target merged with noise. The
//! threshold is therefore raised to at least
//!
//!   t_floor = b + k·σ_n,
//!
//! with b the median of the samples (targets cover well under half of a
//! measurement image) and σ_n the pixel noise from the median absolute
//! difference of horizontal neighbours, σ_n = median|I(x+1) − I(x)| /
//! (√2·0.6745): the differences cancel the background's slow variation
//! (illumination gradients, vignetting) that would inflate a plain MAD.
//! With k = 4 a background pixel is above t_floor with probability
//! 3·10⁻⁵ (about a hundred isolated single pixels in a 2048x1536 frame,
//! all far below the minimum blob area). When the background is quiet,
//! t_floor is below Otsu's t and changes nothing.

use crate::pipeline::image::{BitDepth, GrayImage};

/// Otsu's threshold, the noise floor, and what they were computed from
/// (sample units).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct AutomaticThreshold {
    /// The threshold used: foreground is strictly above it.
    pub threshold: u16,
    /// Otsu's threshold on its own.
    pub otsu: u16,
    /// The background level b (median of the samples).
    pub background: f64,
    /// The pixel noise σ_n (median absolute neighbour difference / 0.954).
    pub noise_sigma: f64,
    /// k of the floor b + k·σ_n.
    pub floor_sigmas: f64,
}

impl AutomaticThreshold {
    /// Whether the noise floor, not Otsu's threshold, set the threshold.
    pub fn raised(&self) -> bool {
        self.threshold > self.otsu
    }
}

/// Otsu's threshold raised to `background + floor_sigmas·σ_n` (never above
/// the image's largest sample value − 1, so a bright target can still be
/// found); `None` for a flat image (one histogram bin).
pub fn automatic_threshold(image: &GrayImage, floor_sigmas: f64) -> Option<AutomaticThreshold> {
    let shift = match image.depth() {
        BitDepth::Eight => 0,
        BitDepth::Sixteen => 8,
    };
    let mut hist = [0u32; 256];
    // |I(x+1) − I(x)| at full resolution; differences of 4095 and more
    // (σ_n of several thousand 16-bit units) share the last bin.
    let mut diffs = [0u32; DIFF_BINS];
    // About 64k samples whatever the image size (every sample of a small
    // image, every 6th of every 6th row of a 2048x1536 frame); the
    // differences on every 4th of those rows (≥ 16k: the MAD's relative
    // standard error is 1.17/√n, under 1 %).
    let pixels = image.width() as f64 * image.height() as f64;
    let step = ((pixels / 65536.0).sqrt().floor() as usize).clamp(1, 16);
    for (i, y) in (0..image.height()).step_by(step).enumerate() {
        let row = image.row(y);
        for &v in row.iter().step_by(step) {
            hist[(v >> shift) as usize] += 1;
        }
        if i % 4 == 0 {
            let mut x = 0;
            while x + 1 < row.len() {
                diffs[(row[x].abs_diff(row[x + 1]) as usize).min(DIFF_BINS - 1)] += 1;
                x += step;
            }
        }
    }
    let (otsu_bin, top_bin) = otsu_bin(&hist)?;
    let bin_width = (1u32 << shift) as f64;
    // Foreground is strictly above the threshold: bin t and below is
    // background; for 16 bits that is every value up to the bin's top.
    let otsu = (((otsu_bin as u32 + 1) << shift) - 1) as u16;
    // Bin k holds the values [k·w, k·w + w − 1]: the interpolated median
    // in bin units maps to (p + ½)·w − ½ (p itself for 8 bits).
    let background = (histogram_median(&hist) + 0.5) * bin_width - 0.5;
    let noise_sigma = histogram_median(&diffs) / MEDIAN_ABS_DIFF_PER_SIGMA;
    let floor = background + floor_sigmas * noise_sigma;
    // The brightest bin's lowest value − 1 keeps that bin in the foreground.
    let ceiling = ((top_bin as u32) << shift).saturating_sub(1) as f64;
    let threshold = if floor > otsu as f64 {
        floor.min(ceiling).max(otsu as f64).floor() as u16
    } else {
        otsu
    };
    Some(AutomaticThreshold {
        threshold,
        otsu,
        background,
        noise_sigma,
        floor_sigmas,
    })
}

const DIFF_BINS: usize = 4096;

/// median|d| of d ~ N(0, 2σ²) is 0.6745·√2·σ.
const MEDIAN_ABS_DIFF_PER_SIGMA: f64 = 0.674_489_750_196_081_7 * std::f64::consts::SQRT_2;

/// The bin maximising the between-class variance and the highest non-empty
/// bin; `None` when fewer than two bins are occupied.
fn otsu_bin(hist: &[u32; 256]) -> Option<(usize, usize)> {
    let total: u64 = hist.iter().map(|&h| h as u64).sum();
    let sum_all: f64 = hist
        .iter()
        .enumerate()
        .map(|(i, &h)| i as f64 * h as f64)
        .sum();
    let (mut w0, mut sum0) = (0u64, 0.0f64);
    let mut best: Option<(f64, usize)> = None;
    for (t, &h) in hist.iter().enumerate() {
        w0 += h as u64;
        sum0 += t as f64 * h as f64;
        let w1 = total - w0;
        if w0 == 0 || w1 == 0 {
            continue;
        }
        let m0 = sum0 / w0 as f64;
        let m1 = (sum_all - sum0) / w1 as f64;
        let between = w0 as f64 * w1 as f64 * (m0 - m1) * (m0 - m1);
        if best.is_none_or(|(b, _)| between > b) {
            best = Some((between, t));
        }
    }
    let top = hist.iter().rposition(|&h| h > 0)?;
    best.map(|(_, t)| (t, top))
}

/// The median of integer values counted in `hist` (bin k holds the value
/// k), interpolated within the median's bin as if its values were spread
/// evenly over [k − ½, k + ½] (clipped at 0), so a σ_n of one or two gray
/// levels is not rounded to a whole level.
/// 0 for an empty histogram.
fn histogram_median(hist: &[u32]) -> f64 {
    let total: u64 = hist.iter().map(|&h| h as u64).sum();
    let half = total as f64 / 2.0;
    let mut below = 0u64;
    for (k, &h) in hist.iter().enumerate() {
        let h = h as u64;
        if h > 0 && (below + h) as f64 >= half {
            let lo = (k as f64 - 0.5).max(0.0);
            let hi = k as f64 + 0.5;
            return lo + (hi - lo) * (half - below as f64) / h as f64;
        }
        below += h;
    }
    0.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_distr::{Distribution, Normal};

    /// Background `bg` with Gaussian noise `sigma` and `bright` disc pixels
    /// of value `fg` (a few per cent of the image, as targets are).
    fn noisy(bg: f64, fg: f64, sigma: f64, depth: BitDepth, seed: u64) -> GrayImage {
        let (w, h) = (400usize, 300usize);
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
        let noise = Normal::new(0.0, sigma).unwrap();
        let top = match depth {
            BitDepth::Eight => 255.0,
            BitDepth::Sixteen => 65535.0,
        };
        let mut data = Vec::with_capacity(w * h);
        for y in 0..h {
            for x in 0..w {
                let (dx, dy) = (x as f64 - 200.0, y as f64 - 150.0);
                let level = if dx * dx + dy * dy < 30.0 * 30.0 {
                    fg
                } else {
                    bg
                };
                let v = level + noise.sample(&mut rng);
                data.push(v.round().clamp(0.0, top) as u16);
            }
        }
        GrayImage::from_vec(w as u32, h as u32, depth, data).unwrap()
    }

    #[test]
    fn otsu_splits_a_bimodal_histogram() {
        let mut data = vec![20u16; 64 * 64];
        for v in data.iter_mut().take(64 * 16) {
            *v = 200;
        }
        let img = GrayImage::from_vec(64, 64, BitDepth::Eight, data).unwrap();
        let t = automatic_threshold(&img, 0.0).unwrap().otsu;
        assert!((20..200).contains(&t), "{t}");
        // No noise: σ_n is what the interpolated median makes of all-zero
        // differences (a quarter level), the floor one level above the
        // background, and a threshold there separates the classes as well.
        let auto = automatic_threshold(&img, 4.0).unwrap();
        assert_eq!(auto.otsu, t);
        assert!(auto.noise_sigma < 0.3, "{}", auto.noise_sigma);
        assert!(
            auto.threshold == t || auto.threshold == 21,
            "{}",
            auto.threshold
        );
        assert_eq!(
            automatic_threshold(&GrayImage::filled(9, 9, BitDepth::Eight, 7).unwrap(), 4.0),
            None
        );
    }

    #[test]
    fn noise_is_measured_from_neighbour_differences() {
        for sigma in [1.0, 2.0, 5.0, 8.0] {
            let img = noisy(40.0, 90.0, sigma, BitDepth::Eight, 3);
            let auto = automatic_threshold(&img, 4.0).unwrap();
            // 30k differences (every 4th row): the MAD's relative standard
            // error is 1.17/√n ≈ 0.7 %; rounding to whole gray levels adds
            // 1/12 gray² to the variance (≈ 2 % at σ 2).
            let expected = (sigma * sigma + 1.0 / 12.0).sqrt();
            assert!(
                (auto.noise_sigma - expected).abs() < 0.03 * expected + 0.02,
                "σ {sigma}: measured {}",
                auto.noise_sigma
            );
            assert!((auto.background - 40.0).abs() < 0.3, "{}", auto.background);
        }
    }

    #[test]
    fn a_threshold_inside_the_background_noise_is_raised() {
        // Contrast 50 over σ 8 with the disc at 2.4 % of the image: Otsu
        // splits the background's Gaussian.
        let img = noisy(40.0, 90.0, 8.0, BitDepth::Eight, 5);
        let auto = automatic_threshold(&img, 4.0).unwrap();
        assert!(auto.otsu < 60, "Otsu alone {}", auto.otsu);
        let floor = auto.background + 4.0 * auto.noise_sigma;
        assert_eq!(auto.threshold, floor.floor() as u16);
        assert!((70..76).contains(&auto.threshold), "{}", auto.threshold);
        // A quiet background leaves Otsu's threshold alone. (With empty
        // bins between the classes every t there has the same between-class
        // variance; the first, just above the background's tail, is taken.)
        let quiet = automatic_threshold(&noisy(40.0, 200.0, 2.0, BitDepth::Eight, 5), 4.0).unwrap();
        assert_eq!(quiet.threshold, quiet.otsu);
        assert!((46..60).contains(&quiet.otsu), "{}", quiet.otsu);
    }

    #[test]
    fn sixteen_bit_images_scale_the_floor() {
        let img = noisy(
            40.0 * 257.0,
            90.0 * 257.0,
            8.0 * 257.0,
            BitDepth::Sixteen,
            5,
        );
        let auto = automatic_threshold(&img, 4.0).unwrap();
        assert!(
            (auto.noise_sigma / 257.0 - 8.0).abs() < 0.25,
            "{}",
            auto.noise_sigma
        );
        // The median within a 256-wide bin: a few units of the 16-bit scale.
        assert!(
            (auto.background / 257.0 - 40.0).abs() < 0.3,
            "{}",
            auto.background
        );
        let t = auto.threshold as f64 / 257.0;
        assert!((70.0..76.0).contains(&t), "{t}");
    }

    #[test]
    fn the_floor_never_hides_the_brightest_pixels() {
        // Targets barely above a very noisy background: the floor would be
        // above the brightest sample; the threshold stops below it.
        let img = noisy(100.0, 130.0, 20.0, BitDepth::Eight, 9);
        let auto = automatic_threshold(&img, 40.0).unwrap();
        let brightest = *img.data().iter().max().unwrap();
        assert!(
            auto.threshold < brightest,
            "{} vs {brightest}",
            auto.threshold
        );
        let mut rng = rand::rngs::StdRng::seed_from_u64(1);
        let data: Vec<u16> = (0..64 * 64).map(|_| rng.random_range(0..=255)).collect();
        let uniform = GrayImage::from_vec(64, 64, BitDepth::Eight, data).unwrap();
        let auto = automatic_threshold(&uniform, 4.0).unwrap();
        assert!(auto.threshold <= 254 && auto.noise_sigma.is_finite());
    }
}
