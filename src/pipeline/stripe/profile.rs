//! One cross-section of a stripe and its background.
//!
//! A section is a short run of pixels across the stripe: a column window
//! for the horizontal stripe, a row window for the vertical one (seed 000:
//! "the row/column-wise scan of the stripe image"). Its samples `v_i` sit at
//! integer positions `start + i` along the section axis (image y for a
//! column, image x for a row), pixel centres as in FORMATS.md.
//!
//! # Background
//!
//! A constant offset under a Gaussian only scales the fit; a *sloped*
//! background (ambient light falling across the screen) skews it and moves
//! every centre the same way, i.e. shifts the fitted line. So the background
//! is modelled as linear along the section, `b(i) = b_0 + b_1 i`, through
//! the means of the `k = max(2, n/6)` outermost samples at each end (the
//! window is wide enough, ≥ 2x the above-threshold half-width plus 3 px, for
//! those to be stripe-free). Every section method sees the background-free
//! signal `z_i = v_i − b(i)`.

/// Which image axis a section runs along.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SectionAxis {
    /// A column window (sections of the horizontal stripe).
    Column,
    /// A row window (sections of the vertical stripe).
    Row,
}

/// A cross-section: samples, their first position and the sensor maximum.
#[derive(Debug, Clone, Copy)]
pub struct Profile<'a> {
    /// Samples along the section axis.
    pub values: &'a [u16],
    /// Image coordinate (px) of `values[0]` along the section axis.
    pub start_px: i64,
    /// Saturation value (255 or 65535).
    pub saturation: u16,
}

/// A linear background `b(i) = offset + slope · i` along a profile.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Background {
    /// Level at sample 0 (gray).
    pub offset_gray: f64,
    /// Change per sample (gray/px).
    pub slope_gray_per_px: f64,
}

impl Background {
    /// The background at sample index `i`.
    #[inline]
    pub fn at(&self, i: usize) -> f64 {
        self.offset_gray + self.slope_gray_per_px * i as f64
    }
}

/// Estimates the linear background from both ends of the profile; `None`
/// for profiles shorter than 6 samples.
pub fn estimate_background(values: &[u16]) -> Option<Background> {
    let n = values.len();
    if n < 6 {
        return None;
    }
    let k = (n / 6).max(2);
    // Integer sums: exact, and cheaper than converting every sample.
    let sum = |s: &[u16]| s.iter().map(|&v| v as u64).sum::<u64>() as f64;
    let left = sum(&values[..k]) / k as f64;
    let right = sum(&values[n - k..]) / k as f64;
    let (il, ir) = (
        0.5 * (k as f64 - 1.0),
        n as f64 - 1.0 - 0.5 * (k as f64 - 1.0),
    );
    let slope = (right - left) / (ir - il);
    Some(Background {
        offset_gray: left - slope * il,
        slope_gray_per_px: slope,
    })
}

/// `x` rounded to the nearest index (halves up); 0 for negative `x`. A
/// cast instead of `f64::round`, which is a library call on baseline
/// x86-64 and shows in the per-section budget.
#[inline]
pub fn round_index(x: f64) -> usize {
    (x + 0.5) as usize
}

/// Longest profile kept on the stack by [`with_signal`] (longer ones use
/// the heap; the pipeline reuses one buffer per stripe instead), and the
/// longest fit window IGCF-W keeps its mask on the stack for.
pub const STACK_SAMPLES: usize = 64;

/// What every section method needs first, computed once per section (the
/// fused default runs three estimators on it): the background, the
/// background-free samples `z_i = v_i − b(i)` (in the caller's buffer),
/// the coarse centre and the saturation count.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prepared {
    /// The linear background.
    pub bg: Background,
    /// The coarse centre (sample index, may be half-integer): the middle
    /// of the longest saturated run if there is one (the clipped core is
    /// symmetric about the true centre), otherwise the brightest sample.
    pub center: f64,
    /// Samples in saturated runs of two or more (the seed's rule excludes them).
    pub excluded: u32,
    /// The largest background-free sample.
    pub zmax: f64,
}

impl Prepared {
    /// The sample at the coarse centre and its background-free value `z`,
    /// or [`SectionReject::NoSignal`] if it is not above the background:
    /// where every centroid- and parabola-type estimator starts.
    pub fn peak(&self, z: &[f64]) -> Result<(usize, f64), SectionReject> {
        let p = round_index(self.center);
        match z.get(p) {
            Some(&zp) if zp > 0.0 => Ok((p, zp)),
            _ => Err(SectionReject::NoSignal),
        }
    }
}

/// Which end of a section window the image border cut short.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Clip {
    /// Neither: the full window, linear background from both ends.
    #[default]
    None,
    /// The start (a stripe near the top or left border).
    Start,
    /// The end (near the bottom or right border).
    End,
}

/// The background of a window cut short at one end by the image border:
/// the short end's samples may hold the stripe's tail, so the background
/// is the constant level of the intact end's outer `max(2, n/6)` samples.
/// A real background gradient along the section then shifts the centre
/// by about `b₁σ²/A` (0.0004 px for 0.01 gray/px at σ = 3 px and a
/// 235-gray peak); the caller reports such sections.
pub fn estimate_background_clipped(values: &[u16], clip: Clip) -> Option<Background> {
    let n = values.len();
    if n < 6 {
        return None;
    }
    let k = (n / 6).max(2);
    let mean = |s: &[u16]| s.iter().map(|&v| v as u64).sum::<u64>() as f64 / k as f64;
    let level = match clip {
        Clip::None => return estimate_background(values),
        Clip::Start => mean(&values[n - k..]),
        Clip::End => mean(&values[..k]),
    };
    Some(Background {
        offset_gray: level,
        slope_gray_per_px: 0.0,
    })
}

/// Background, background-free samples (written to `z`, which must be as
/// long as the profile) and coarse centre of a profile; rejects profiles
/// shorter than 7 samples and profiles with nothing above the background.
pub fn prepare(profile: &Profile, z: &mut [f64]) -> Result<Prepared, SectionReject> {
    prepare_clipped(profile, z, Clip::None)
}

/// [`prepare`] for a window the image border cut short at `clip` (see
/// [`estimate_background_clipped`]).
pub fn prepare_clipped(
    profile: &Profile,
    z: &mut [f64],
    clip: Clip,
) -> Result<Prepared, SectionReject> {
    let v = profile.values;
    if v.len() < 7 || z.len() < v.len() {
        return Err(SectionReject::TooShort);
    }
    let bg = estimate_background_clipped(v, clip).ok_or(SectionReject::TooShort)?;
    let (center, excluded, zmax) = fill_and_center(v, &mut z[..v.len()], &bg, profile.saturation);
    if zmax <= 0.0 {
        return Err(SectionReject::NoSignal);
    }
    Ok(Prepared {
        bg,
        center,
        excluded,
        zmax,
    })
}

/// One pass: `z_i = v_i − b(i)` and the coarse centre (equal to
/// [`coarse_center`]). The background runs as a sum (an integer-to-float
/// conversion per sample would cost more than the add).
fn fill_and_center(v: &[u16], z: &mut [f64], bg: &Background, saturation: u16) -> (f64, u32, f64) {
    let mut best_run = (0usize, 0usize);
    let mut excluded = 0u32;
    let (mut arg, mut zmax) = (0usize, f64::NEG_INFINITY);
    let mut run_start = None;
    let mut b = bg.offset_gray;
    for (i, (zi, &vi)) in z.iter_mut().zip(v).enumerate() {
        *zi = vi as f64 - b;
        b += bg.slope_gray_per_px;
        if *zi > zmax {
            zmax = *zi;
            arg = i;
        }
        if vi == saturation {
            run_start.get_or_insert(i);
        } else if let Some(start) = run_start.take() {
            note_run(start, i, &mut excluded, &mut best_run);
        }
    }
    if let Some(start) = run_start {
        note_run(start, v.len(), &mut excluded, &mut best_run);
    }
    (run_middle(best_run, arg), excluded, zmax)
}

fn run_middle(best_run: (usize, usize), arg: usize) -> f64 {
    if best_run.1 >= 2 {
        best_run.0 as f64 + 0.5 * (best_run.1 as f64 - 1.0)
    } else {
        arg as f64
    }
}

/// Runs `f` on the prepared profile with its background-free samples in a
/// stack buffer (heap for profiles longer than [`STACK_SAMPLES`]).
pub fn with_signal<T>(
    profile: &Profile,
    f: impl FnOnce(&Prepared, &[f64]) -> Result<T, SectionReject>,
) -> Result<T, SectionReject> {
    let n = profile.values.len();
    let mut stack = [0.0f64; STACK_SAMPLES];
    let mut heap = Vec::new();
    let z: &mut [f64] = if n <= STACK_SAMPLES {
        &mut stack[..n]
    } else {
        heap.resize(n, 0.0);
        &mut heap
    };
    let prep = prepare(profile, z)?;
    f(&prep, z)
}

/// The coarse centre (sample index, may be half-integer), the number of
/// samples in saturated runs of two or more and the largest
/// background-free sample `max z_i`.
pub fn coarse_center(values: &[u16], z: &[f64], saturation: u16) -> (f64, u32, f64) {
    let mut best_run = (0usize, 0usize);
    let mut excluded = 0u32;
    let (mut arg, mut zmax) = (0usize, f64::NEG_INFINITY);
    let mut run_start = None;
    for (i, (&v, &zi)) in values.iter().zip(z).enumerate() {
        if zi > zmax {
            zmax = zi;
            arg = i;
        }
        if v == saturation {
            run_start.get_or_insert(i);
        } else if let Some(start) = run_start.take() {
            note_run(start, i, &mut excluded, &mut best_run);
        }
    }
    if let Some(start) = run_start {
        note_run(start, values.len(), &mut excluded, &mut best_run);
    }
    (run_middle(best_run, arg), excluded, zmax)
}

fn note_run(start: usize, end: usize, excluded: &mut u32, best: &mut (usize, usize)) {
    let len = end - start;
    if len >= 2 {
        *excluded += len as u32;
        if len > best.1 {
            *best = (start, len);
        }
    }
}

/// The sub-pixel centre of one cross-section, from any section method.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SectionCenter {
    /// Centre along the section axis, image coordinate (px).
    pub center_px: f64,
    /// Fitted Gaussian width along the section axis (px); the second-moment
    /// width for gray gravity.
    pub width_px: f64,
    /// Fitted amplitude above the background (gray).
    pub amplitude_gray: f64,
    /// Number of samples that entered the estimate.
    pub used: u32,
    /// Samples excluded by the saturation rule (IGCF only).
    pub saturated_excluded: u32,
}

/// Why a section gave no centre (the section is skipped, not an error).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SectionReject {
    /// The profile is too short for the method.
    TooShort,
    /// No sample rises above the background.
    NoSignal,
    /// Fewer than 5 usable samples remain after the saturation rule.
    TooFewUsable,
    /// The fit failed or converged outside the window / to an absurd width.
    BadFit,
}

/// A section across a Gaussian stripe on a sloped background,
/// `base_gray + slope_gray · i + peak · exp(−(i − centre)²/2σ²)`, rounded
/// and clipped to 8 bits (tests of the per-section estimators).
#[cfg(test)]
pub fn sloped_gaussian_profile(
    (base_gray, slope_gray): (f64, f64),
    center: f64,
    sigma: f64,
    peak: f64,
    n: usize,
) -> Vec<u16> {
    (0..n)
        .map(|i| {
            let d = i as f64 - center;
            let v =
                base_gray + slope_gray * i as f64 + peak * (-d * d / (2.0 * sigma * sigma)).exp();
            v.round().clamp(0.0, 255.0) as u16
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn background_of_a_ramp_is_exact() {
        let v: Vec<u16> = (0..24).map(|i| 10 + 2 * i).collect();
        let b = estimate_background(&v).unwrap();
        assert!((b.offset_gray - 10.0).abs() < 1e-12);
        assert!((b.slope_gray_per_px - 2.0).abs() < 1e-12);
        assert!((b.at(5) - 20.0).abs() < 1e-12);
    }

    #[test]
    fn prepared_samples_are_background_free() {
        let v: Vec<u16> = (0..20)
            .map(|i| 10 + i + if (8..11).contains(&i) { 200 } else { 0 })
            .collect();
        let p = Profile {
            values: &v,
            start_px: 0,
            saturation: 255,
        };
        let mut z = vec![0.0; v.len()];
        let prep = prepare(&p, &mut z).unwrap();
        assert!((z[0]).abs() < 1e-12 && (z[19]).abs() < 1e-12);
        assert!((z[9] - 200.0).abs() < 1e-12, "{z:?}");
        assert_eq!((prep.center, prep.excluded), (8.0, 0));
        let r = with_signal(&p, |prep, z| Ok((prep.zmax, z.len()))).unwrap();
        assert_eq!(r, (200.0, 20));
        let mut short = vec![0.0; 3];
        assert_eq!(prepare(&p, &mut short), Err(SectionReject::TooShort));
        // The fast path agrees with the reference on saturated profiles.
        let sat: Vec<u16> = (0..30)
            .map(|i| (20 + i + if (11..16).contains(&i) { 300 } else { 0 }).min(255) as u16)
            .collect();
        let p = Profile {
            values: &sat,
            start_px: 0,
            saturation: 255,
        };
        let mut z = vec![0.0; sat.len()];
        let prep = prepare(&p, &mut z).unwrap();
        assert_eq!(
            (prep.center, prep.excluded, prep.zmax),
            coarse_center(&sat, &z, 255)
        );
        assert_eq!((prep.center, prep.excluded), (13.0, 5));
    }

    #[test]
    fn clipped_windows_take_the_intact_end() {
        let v: Vec<u16> = (0..24).map(|i| if i < 4 { 90 } else { 30 }).collect();
        let b = estimate_background_clipped(&v, Clip::Start).unwrap();
        assert_eq!((b.offset_gray, b.slope_gray_per_px), (30.0, 0.0));
        let b = estimate_background_clipped(&v, Clip::End).unwrap();
        assert_eq!((b.offset_gray, b.slope_gray_per_px), (90.0, 0.0));
        assert_eq!(
            estimate_background_clipped(&v, Clip::None),
            estimate_background(&v)
        );
    }

    #[test]
    fn short_profile_has_no_background() {
        assert_eq!(estimate_background(&[1, 2, 3, 4, 5]), None);
    }
}
