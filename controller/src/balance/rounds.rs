//! Learning from scratch in rounds: fitted Q-iteration, its linear distillation, and the
//! distillation as the next round's prior, with the best candidate chosen on held-out episodes.
//!
//! Each round trains run 3 (FQI, Extra-Trees) on the task: the first from random actions, every
//! later one with its first batch of episodes collected under the previous round's linear fit
//! (as the thesis loaded earlier runs' episodes, [`train::train_fqi`]). The round's greedy FQI
//! policy is then traced over `fit` evaluation episodes and the relative regression of §4.3.1
//! is fitted to them ([`analysis::regressions`]). Both candidates, the greedy FQI policy and its
//! fit, are evaluated on `select` episodes whose seeds neither training nor the fit used; the
//! best of all rounds is the result. Rounds are not monotone (a round may fall back), which is
//! why the choice is made on held-out episodes and not by taking the last round.
//!
//! Everything random comes from `seed`: the same seed gives the same rounds.

use serde::Serialize;
use sim_backend::SimConfig;

use super::analysis::{self, Regression, VelocitySource};
use super::env::TaskConfig;
use super::eval::{self, EvalPlan, EvalReport};
use super::policy::{BalancePolicy, LinearPolicy};
use super::train::{self, Progress, Trained};
use crate::pcpg::gait::Gait;

/// What a sequence of rounds does.
#[derive(Clone, Debug)]
pub struct RoundsPlan {
    /// Rounds to run (≥ 1).
    pub rounds: usize,
    /// Training episodes of the first round (from scratch).
    pub first_episodes: usize,
    /// Training episodes of every later round.
    pub episodes: usize,
    /// Episodes collected between two FQI fits.
    pub per_fit: usize,
    /// The evaluation episodes the linear fit is made on (traced under the greedy FQI policy).
    pub fit: EvalPlan,
    /// The held-out episodes both candidates are scored on.
    pub select: EvalPlan,
    /// The lateral velocity the fit reads (the task's state must read the same).
    pub velocity: VelocitySource,
    /// Seed of the training (every round trains with it).
    pub seed: u64,
}

/// Which of a round's two policies.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Candidate {
    /// The greedy policy of the round's Q-function.
    Fqi,
    /// Its relative linear fit.
    Fit,
}

/// One finished round.
#[derive(Clone, Debug)]
pub struct Round {
    /// Its number, from 1.
    pub round: usize,
    /// The training run (its greedy policy, every episode, wall times).
    pub trained: Trained,
    /// The greedy FQI policy on the fit episodes.
    pub fqi_on_fit: EvalReport,
    /// The relative regression (`None` if singular) and its policy.
    pub fit: Option<(Regression, LinearPolicy)>,
    /// The greedy FQI policy on the selection episodes.
    pub fqi_select: EvalReport,
    /// The fit on the selection episodes.
    pub fit_select: Option<EvalReport>,
    /// Wall time of the round: training, tracing, fitting and both selections (s).
    pub wall_s: f64,
}

impl Round {
    /// The round's better candidate on the selection episodes (mean steps; the fit on a tie).
    pub fn best(&self) -> (Candidate, &EvalReport) {
        match &self.fit_select {
            Some(fit) if fit.mean_steps >= self.fqi_select.mean_steps => (Candidate::Fit, fit),
            _ => (Candidate::Fqi, &self.fqi_select),
        }
    }

    /// The policy of `candidate` (the greedy FQI policy if the round has no fit).
    pub fn policy(&self, candidate: Candidate) -> BalancePolicy {
        match (candidate, &self.fit) {
            (Candidate::Fit, Some((_, p))) => BalancePolicy::Linear(p.clone()),
            _ => self.trained.policy.clone(),
        }
    }
}

/// Why rounds could not run.
#[derive(Debug, thiserror::Error)]
pub enum RoundsError {
    /// The plan does not make sense.
    #[error("invalid rounds plan: {0}")]
    Plan(String),
    /// The simulation did not build.
    #[error(transparent)]
    Sim(#[from] sim_backend::SimError),
}

impl RoundsPlan {
    /// Checks the plan against `task`.
    pub fn validate(&self, task: &TaskConfig) -> Result<(), RoundsError> {
        let bad = |why: String| Err(RoundsError::Plan(why));
        if !(1..=100).contains(&self.rounds) {
            return bad(format!("rounds must be 1..=100, got {}", self.rounds));
        }
        for (name, n) in [("first-round episodes", self.first_episodes), ("episodes", self.episodes)] {
            if !(1..=1_000_000).contains(&n) {
                return bad(format!("{name} must be 1..=1000000, got {n}"));
            }
        }
        for (name, n) in [("fit", self.fit.episodes), ("select", self.select.episodes), ("per fit", self.per_fit)] {
            if !(1..=10_000).contains(&n) {
                return bad(format!("{name} episodes must be 1..=10000, got {n}"));
            }
        }
        if task.state != self.velocity.state() {
            return bad(format!("the task reads {:?} but the fit reads the {:?} velocity", task.state, self.velocity));
        }
        let (fit, select) = (self.fit.seed..self.fit.seed + self.fit.episodes as u64, self.select.seed);
        if fit.contains(&select) || (select..select + self.select.episodes as u64).contains(&self.fit.seed) {
            return bad("the selection episodes must not share seeds with the fit episodes".into());
        }
        Ok(())
    }
}

/// Runs `plan` on `task`, calling `progress(round, p)` during training and `finished(&round)`
/// after each round; returns every round.
pub fn run(
    gait: &Gait,
    sim: &SimConfig,
    task: &TaskConfig,
    plan: &RoundsPlan,
    mut progress: impl FnMut(usize, Progress),
    mut finished: impl FnMut(&Round),
) -> Result<Vec<Round>, RoundsError> {
    plan.validate(task)?;
    let mut rounds: Vec<Round> = Vec::with_capacity(plan.rounds);
    for r in 1..=plan.rounds {
        let t0 = std::time::Instant::now();
        let prior = rounds.last().and_then(|last| last.fit.as_ref()).map(|(_, p)| BalancePolicy::Linear(p.clone()));
        let episodes = if r == 1 { plan.first_episodes } else { plan.episodes };
        let trained =
            train::train_fqi(gait, sim, task, episodes, plan.per_fit, plan.seed, prior.as_ref(), |p| progress(r, p))?;
        let (outcomes, traces) = eval::traced(gait, sim, task, &trained.policy, &plan.fit, plan.fit.episodes)?;
        let fqi_on_fit = eval::summarise(&outcomes, task.max_steps, task.feedback.ticks_per_step);
        let fit =
            analysis::regressions(&traces, plan.velocity).0.map(|reg| (reg.clone(), analysis::relative_policy(&reg)));
        let fqi_select = eval::evaluate(gait, sim, task, &trained.policy, &plan.select)?.0;
        let fit_select = fit
            .as_ref()
            .map(|(_, p)| eval::evaluate(gait, sim, task, &BalancePolicy::Linear(p.clone()), &plan.select).map(|r| r.0))
            .transpose()?;
        let round =
            Round { round: r, trained, fqi_on_fit, fit, fqi_select, fit_select, wall_s: t0.elapsed().as_secs_f64() };
        finished(&round);
        rounds.push(round);
    }
    Ok(rounds)
}

/// The best candidate of all `rounds` on the selection episodes: (round index, candidate); the
/// earlier round on a tie.
pub fn best(rounds: &[Round]) -> Option<(usize, Candidate)> {
    let mut best: Option<(usize, Candidate, f64)> = None;
    for (i, r) in rounds.iter().enumerate() {
        let (c, report) = r.best();
        if best.is_none_or(|(_, _, m)| report.mean_steps > m) {
            best = Some((i, c, report.mean_steps));
        }
    }
    best.map(|(i, c, _)| (i, c))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::balance::env::StateKind;

    fn report(mean_steps: f64) -> EvalReport {
        EvalReport {
            episodes: 1,
            mean_steps,
            se_steps: 0.0,
            cap_fraction: 0.0,
            mean_walked_m: 0.0,
            falls: 1,
            mean_walked_s: 0.0,
        }
    }

    fn round(round: usize, fqi: f64, fit: Option<f64>) -> Round {
        let linear = LinearPolicy::default();
        let regression = Regression {
            regressors: vec![],
            intercept: 0.0,
            coefficients: vec![],
            regressor_sd: vec![],
            coefficients_over_sd: vec![],
            mse: 0.0,
        };
        Round {
            round,
            trained: Trained { policy: BalancePolicy::None, history: vec![], wall_s: vec![] },
            fqi_on_fit: report(0.0),
            fit: fit.map(|_| (regression, linear)),
            fqi_select: report(fqi),
            fit_select: fit.map(report),
            wall_s: 0.0,
        }
    }

    #[test]
    fn the_best_candidate_of_all_rounds_wins_on_the_held_out_episodes() {
        // Round 2 falls back; the fit of round 1 is the best; a later tie does not replace it.
        let rounds = [round(1, 300.0, Some(2000.0)), round(2, 250.0, Some(200.0)), round(3, 2000.0, None)];
        assert_eq!(best(&rounds), Some((0, Candidate::Fit)));
        assert!(matches!(rounds[0].policy(Candidate::Fit), BalancePolicy::Linear(_)));
        assert!(matches!(rounds[0].policy(Candidate::Fqi), BalancePolicy::None));
        // A greedy FQI policy better than every fit is chosen.
        let rounds = [round(1, 300.0, Some(2000.0)), round(2, 2100.0, Some(900.0))];
        assert_eq!(best(&rounds), Some((1, Candidate::Fqi)));
        assert_eq!(best(&[]), None);
    }

    #[test]
    fn a_plan_whose_selection_shares_seeds_with_the_fit_is_refused() {
        let task = TaskConfig::project(StateKind::FourEstimated);
        let plan = RoundsPlan {
            rounds: 2,
            first_episodes: 10,
            episodes: 10,
            per_fit: 5,
            fit: EvalPlan::standard(20, 0),
            select: EvalPlan::standard(20, 1000),
            velocity: VelocitySource::Estimated,
            seed: 0,
        };
        assert!(plan.validate(&task).is_ok());
        for select_seed in [0, 19, 10] {
            let bad = RoundsPlan { select: EvalPlan::standard(20, select_seed), ..plan.clone() };
            assert!(bad.validate(&task).expect_err("refused").to_string().contains("share seeds"), "{select_seed}");
        }
        // The selection may end just before the fit starts, or start just after it.
        let fit_later =
            RoundsPlan { fit: EvalPlan::standard(20, 20), select: EvalPlan::standard(20, 0), ..plan.clone() };
        assert!(fit_later.validate(&task).is_ok());
        let wrong_state = plan.validate(&TaskConfig::project(StateKind::Four)).expect_err("refused").to_string();
        assert!(wrong_state.contains("Estimated"), "{wrong_state}");
        let none = RoundsPlan { rounds: 0, ..plan };
        assert!(none.validate(&task).expect_err("refused").to_string().contains("rounds must be"));
    }
}
