//! The iterative corrector of seed 001 §4.4 (Fig. 14): measure, move by the
//! whole correction (eq. 15), repeat until every component of the error is
//! below the tolerance (0.1 mm and 0.1°, §4.4.1).
//!
//! # Stopping
//!
//! The seed stops on success only. A loop on a real robot must also stop
//! when it does not get there: with a wrong hand-eye X, a robot that does
//! not move as told, or a measurement that no longer sees the spindle, the
//! full correction may shrink the error slowly, not at all, or make it
//! grow. Progress is judged on the error in units of the tolerance,
//! r = max_i |e_i| / tol_i (r < 1 is success). The loop stops with
//! [`NotConverging`]
//!
//! - at once when r exceeds `growth_limit` times the first measurement's r
//!   (it is running away: never move again);
//! - when `stall_moves` consecutive moves each fail to bring r below
//!   `min_reduction` times its value before the move — and r is not
//!   already within twice the tolerance, where the floor of the robot's
//!   scatter and the measurement noise makes any ratio possible;
//! - when `max_moves` moves have been made.
//!
//! With the full correction the error after a move is the calibration's
//! and the robot's error on that move, so a healthy loop reduces r by a
//! factor of ten or more per move: 0.8 leaves ample room.

use nalgebra::Vector6;
use serde::Serialize;

use super::{finite_vector, positive, CorrectionError, Tolerance};

/// Why the loop gave up.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub enum NotConverging {
    /// The error grew beyond the limit: stopped before moving again.
    Diverging {
        /// Error in tolerance units now.
        ratio: f64,
        /// At the first measurement.
        first_ratio: f64,
    },
    /// Too many moves in a row without enough progress.
    Stalled {
        /// Consecutive moves without progress.
        moves: usize,
        /// Error in tolerance units now.
        ratio: f64,
    },
    /// The move budget is spent.
    MoveBudget {
        /// Moves made.
        moves: usize,
        /// Error in tolerance units now.
        ratio: f64,
    },
}

impl std::fmt::Display for NotConverging {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            NotConverging::Diverging { ratio, first_ratio } => write!(
                f,
                "not converging: the error grew to {ratio:.2}x the tolerance from {first_ratio:.2}x; stopped before the next move"
            ),
            NotConverging::Stalled { moves, ratio } => write!(
                f,
                "not converging: {moves} moves in a row without progress, error {ratio:.2}x the tolerance"
            ),
            NotConverging::MoveBudget { moves, ratio } => write!(
                f,
                "not converging: {moves} moves made, error still {ratio:.2}x the tolerance"
            ),
        }
    }
}

/// What to do after a measurement.
#[derive(Debug, Clone, PartialEq)]
pub enum IterativeDecision {
    /// Every component is within the tolerance.
    Converged,
    /// Move by the whole correction.
    Move,
    /// Stop without success.
    Stop(NotConverging),
}

/// The iterative corrector's settings and state.
#[derive(Debug, Clone, PartialEq)]
pub struct IterativeCorrector {
    /// The stopping rule (every component below it).
    pub tolerance: Tolerance,
    /// Largest number of correction moves.
    pub max_moves: usize,
    /// A move must bring r below this fraction of its previous value.
    pub min_reduction: f64,
    /// Consecutive moves without that progress before giving up.
    pub stall_moves: usize,
    /// Stop when r exceeds this multiple of the first r.
    pub growth_limit: f64,
    first_ratio: Option<f64>,
    last_ratio: Option<f64>,
    moves: usize,
    stalled: usize,
}

impl IterativeCorrector {
    /// The corrector with the seed's tolerance and the module's defaults:
    /// 8 moves, 0.8 reduction, 2 stalled moves, growth limit 1.5.
    pub fn new(tolerance: Tolerance) -> Result<Self, CorrectionError> {
        tolerance.check()?;
        Ok(Self {
            tolerance,
            max_moves: 8,
            min_reduction: 0.8,
            stall_moves: 2,
            growth_limit: 1.5,
            first_ratio: None,
            last_ratio: None,
            moves: 0,
            stalled: 0,
        })
    }

    /// The error in tolerance units: max_i |e_i| / tol_i.
    pub fn ratio(&self, error: &Vector6<f64>) -> f64 {
        (0..6)
            .map(|i| error[i].abs() / self.tolerance.of_axis(i))
            .fold(0.0, f64::max)
    }

    /// Moves decided so far.
    pub fn moves(&self) -> usize {
        self.moves
    }

    /// Decides on the measured `error` (mm, deg). A `Move` counts as made.
    pub fn decide(&mut self, error: &Vector6<f64>) -> Result<IterativeDecision, CorrectionError> {
        finite_vector("error", error)?;
        positive("min_reduction", self.min_reduction)?;
        positive("growth_limit", self.growth_limit)?;
        let ratio = self.ratio(error);
        if self.tolerance.holds(error) {
            return Ok(IterativeDecision::Converged);
        }
        let first_ratio = *self.first_ratio.get_or_insert(ratio);
        if ratio > self.growth_limit * first_ratio {
            return Ok(IterativeDecision::Stop(NotConverging::Diverging {
                ratio,
                first_ratio,
            }));
        }
        if let Some(last) = self.last_ratio {
            if ratio > self.min_reduction * last && ratio > 2.0 {
                self.stalled += 1;
            } else {
                self.stalled = 0;
            }
        }
        self.last_ratio = Some(ratio);
        if self.stalled >= self.stall_moves.max(1) {
            return Ok(IterativeDecision::Stop(NotConverging::Stalled {
                moves: self.stalled,
                ratio,
            }));
        }
        if self.moves >= self.max_moves {
            return Ok(IterativeDecision::Stop(NotConverging::MoveBudget {
                moves: self.moves,
                ratio,
            }));
        }
        self.moves += 1;
        Ok(IterativeDecision::Move)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn e(x: f64, a: f64) -> Vector6<f64> {
        Vector6::new(x, 0.0, 0.0, a, 0.0, 0.0)
    }

    #[test]
    fn a_contracting_loop_converges_and_counts_its_moves() {
        let mut c = IterativeCorrector::new(Tolerance::default()).unwrap();
        // A loop that removes 95 % of the error per move.
        let mut error = e(1.0, 1.0);
        let mut decisions = Vec::new();
        loop {
            let d = c.decide(&error).unwrap();
            decisions.push(d.clone());
            match d {
                IterativeDecision::Move => error *= 0.05,
                _ => break,
            }
        }
        assert_eq!(decisions.last(), Some(&IterativeDecision::Converged));
        assert_eq!(c.moves(), 1);
    }

    #[test]
    fn a_growing_error_stops_before_the_next_move() {
        let mut c = IterativeCorrector::new(Tolerance::default()).unwrap();
        assert_eq!(c.decide(&e(1.0, 0.0)).unwrap(), IterativeDecision::Move);
        let d = c.decide(&e(1.6, 0.0)).unwrap();
        assert!(
            matches!(d, IterativeDecision::Stop(NotConverging::Diverging { ratio, .. }) if (ratio - 16.0).abs() < 1e-9),
            "{d:?}"
        );
    }

    #[test]
    fn a_stalled_loop_stops_and_says_so() {
        let mut c = IterativeCorrector::new(Tolerance::default()).unwrap();
        let mut error = e(1.0, 0.0);
        let mut last = IterativeDecision::Move;
        for _ in 0..10 {
            last = c.decide(&error).unwrap();
            if last != IterativeDecision::Move {
                break;
            }
            error *= 0.95;
        }
        let IterativeDecision::Stop(why) = last else {
            panic!("expected a stop, got {last:?}");
        };
        assert!(
            matches!(why, NotConverging::Stalled { moves: 2, .. }),
            "{why:?}"
        );
        assert!(why.to_string().starts_with("not converging"));
    }

    #[test]
    fn near_the_floor_a_slow_step_is_not_a_stall_but_the_budget_ends_it() {
        let mut c = IterativeCorrector::new(Tolerance::default()).unwrap();
        let mut last = IterativeDecision::Move;
        for _ in 0..20 {
            // 0.15 mm: 1.5x the tolerance, held by (say) a biased measurement.
            last = c.decide(&e(0.15, 0.0)).unwrap();
            if last != IterativeDecision::Move {
                break;
            }
        }
        assert!(
            matches!(
                last,
                IterativeDecision::Stop(NotConverging::MoveBudget { moves: 8, .. })
            ),
            "{last:?}"
        );
    }

    #[test]
    fn bad_input_is_refused() {
        assert!(IterativeCorrector::new(Tolerance { mm: 0.0, deg: 0.1 }).is_err());
        let mut c = IterativeCorrector::new(Tolerance::default()).unwrap();
        assert!(c.decide(&Vector6::from_element(f64::NAN)).is_err());
    }
}
