//! How far a sweep has come and when it will end, in expected seconds
//! rather than runs: runs differ forty-fold in cost (an active tissue's steps
//! are cut short by T1s and rosettes), so a count of runs says little.
//!
//! Each run of the sweep enters with its expected cost (the schedule's,
//! [`crate::schedule`]). The work done is each run's expected cost times the
//! fraction of its simulated time it has covered. The time left is found by
//! playing the rest of the sweep forward on its workers: a running run ends
//! at its own measured pace (simulated time per wall second) once it has
//! one, a waiting run costs its expectation scaled by how far the sweep's
//! runs have so far run over or under theirs, and the waiting runs go, in
//! the sweep's order, to whichever worker comes free first.

/// Where one run of the sweep stands.
#[derive(Clone, Debug, PartialEq)]
enum State {
    Waiting,
    /// Begun at wall time `began`, at simulated time `from`; last seen at
    /// simulated time `t`, wall time `seen`.
    Running {
        began: f64,
        t: f64,
        seen: f64,
    },
    /// Ended (or stopped) after `wall` seconds in this sweep.
    Ended {
        wall: f64,
    },
    /// Finished before this sweep, or left to another: no work here.
    Skipped,
}

#[derive(Clone, Debug, PartialEq)]
struct Entry {
    from: f64,
    t_end: f64,
    expected_s: f64,
    state: State,
}

impl Entry {
    /// The fraction of its simulated time the run has covered.
    fn covered(&self) -> f64 {
        match self.state {
            State::Waiting => 0.0,
            State::Running { t, .. } => {
                ((t - self.from) / (self.t_end - self.from).max(1e-300)).clamp(0.0, 1.0)
            }
            State::Ended { .. } | State::Skipped => 1.0,
        }
    }

    /// Simulated time per wall second since the run began, once it has
    /// moved.
    fn pace(&self) -> Option<f64> {
        match self.state {
            State::Running { began, t, seen } if t > self.from && seen > began => {
                Some((t - self.from) / (seen - began))
            }
            _ => None,
        }
    }
}

/// A run's part of the sweep, as the estimator is told it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Expected {
    /// Simulated time the run starts (or resumes) from, and ends at.
    pub from: f64,
    pub t_end: f64,
    /// Its expected wall seconds from `from` to `t_end`; 0 for a run with
    /// nothing left to do.
    pub expected_s: f64,
}

/// The sweep's progress and its estimate of the time left.
#[derive(Clone, Debug, PartialEq)]
pub struct Progress {
    runs: Vec<Entry>,
    /// The order in which waiting runs are taken.
    order: Vec<usize>,
    workers: usize,
}

impl Progress {
    /// A sweep of `runs`, taken in `order` by `workers` workers.
    pub fn new(runs: &[Expected], order: &[usize], workers: usize) -> Self {
        Self {
            runs: runs
                .iter()
                .map(|e| Entry {
                    from: e.from,
                    t_end: e.t_end,
                    expected_s: e.expected_s.max(0.0),
                    state: State::Waiting,
                })
                .collect(),
            order: order.to_vec(),
            workers: workers.max(1),
        }
    }

    /// Run `i` began at wall time `now` (seconds since the sweep began).
    pub fn start(&mut self, i: usize, now: f64) {
        let from = self.runs[i].from;
        self.runs[i].state = State::Running {
            began: now,
            t: from,
            seen: now,
        };
    }

    /// Run `i` reached simulated time `t` at wall time `now`.
    pub fn observe(&mut self, i: usize, t: f64, now: f64) {
        if let State::Running { began, .. } = self.runs[i].state {
            self.runs[i].state = State::Running {
                began,
                t,
                seen: now,
            };
        }
    }

    /// Run `i` ended (finished, failed or was stopped) at wall time `now`.
    pub fn end(&mut self, i: usize, now: f64) {
        let wall = match self.runs[i].state {
            State::Running { began, .. } => now - began,
            _ => 0.0,
        };
        self.runs[i].state = State::Ended { wall };
    }

    /// Run `i` has nothing to do in this sweep (finished before it, or held
    /// by another sweep).
    pub fn skip(&mut self, i: usize) {
        self.runs[i].state = State::Skipped;
    }

    /// The whole sweep's expected work, in seconds.
    pub fn total_s(&self) -> f64 {
        self.runs
            .iter()
            .filter(|e| e.state != State::Skipped)
            .map(|e| e.expected_s)
            .sum()
    }

    /// The expected work done so far, in seconds.
    pub fn done_s(&self) -> f64 {
        self.runs
            .iter()
            .filter(|e| e.state != State::Skipped)
            .map(|e| e.expected_s * e.covered())
            .sum()
    }

    /// Runs ended in this sweep, and runs with work in it.
    pub fn counts(&self) -> (usize, usize) {
        let live = self.runs.iter().filter(|e| e.state != State::Skipped);
        let ended = live
            .clone()
            .filter(|e| matches!(e.state, State::Ended { .. }))
            .count();
        (ended, live.count())
    }

    /// How far the sweep's runs have run over their expectations so far:
    /// wall seconds spent over expected seconds covered (1 before any).
    fn scale(&self, now: f64) -> f64 {
        let (mut spent, mut covered) = (0.0, 0.0);
        for e in &self.runs {
            match e.state {
                State::Running { began, .. } => {
                    spent += now - began;
                    covered += e.expected_s * e.covered();
                }
                State::Ended { wall } => {
                    spent += wall;
                    covered += e.expected_s;
                }
                State::Waiting | State::Skipped => {}
            }
        }
        if covered > 0.0 && spent > 0.0 {
            spent / covered
        } else {
            1.0
        }
    }

    /// Run `i`'s pace (simulated time per wall second), once it has moved.
    pub fn pace(&self, i: usize) -> Option<f64> {
        self.runs[i].pace()
    }

    /// Seconds until run `i` ends, if it is running: at its own pace once it
    /// has one, else its expectation scaled as the sweep's runs go.
    pub fn run_eta(&self, i: usize, now: f64) -> Option<f64> {
        self.run_left(i, now, self.scale(now))
    }

    fn run_left(&self, i: usize, now: f64, scale: f64) -> Option<f64> {
        let e = &self.runs[i];
        let State::Running { t, seen, .. } = e.state else {
            return None;
        };
        Some(match e.pace() {
            Some(pace) => ((e.t_end - t) / pace - (now - seen)).max(0.0),
            None => e.expected_s * (1.0 - e.covered()) * scale,
        })
    }

    /// Seconds until the sweep ends: the rest of it played forward on its
    /// workers.
    pub fn eta(&self, now: f64) -> f64 {
        let scale = self.scale(now);
        let mut free: Vec<f64> = (0..self.runs.len())
            .filter_map(|i| self.run_left(i, now, scale))
            .collect();
        free.resize(free.len().max(self.workers), 0.0);
        for &i in &self.order {
            if self.runs[i].state == State::Waiting {
                let first = (0..free.len())
                    .min_by(|&a, &b| free[a].total_cmp(&free[b]))
                    .expect("at least one worker");
                free[first] += self.runs[i].expected_s * scale;
            }
        }
        free.into_iter().fold(0.0, f64::max)
    }

    /// The running run expected to end last, and its time left.
    pub fn slowest(&self, now: f64) -> Option<(usize, f64)> {
        let scale = self.scale(now);
        (0..self.runs.len())
            .filter_map(|i| Some((i, self.run_left(i, now, scale)?)))
            .max_by(|a, b| a.1.total_cmp(&b.1))
    }
}

/// Seconds as a person reads them: `42 s`, `3 min 20 s`, `2 h 05 min`.
pub fn duration_text(s: f64) -> String {
    let s = s.max(0.0).round() as u64;
    match s {
        0..60 => format!("{s} s"),
        60..3600 => format!("{} min {:02} s", s / 60, s % 60),
        _ => format!("{} h {:02} min", s / 3600, (s % 3600) / 60),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(expected_s: f64) -> Expected {
        Expected {
            from: 0.0,
            t_end: 100.0,
            expected_s,
        }
    }

    #[test]
    fn work_is_counted_in_expected_seconds() {
        let mut p = Progress::new(&[run(10.0), run(30.0), run(60.0)], &[2, 1, 0], 2);
        assert_eq!((p.total_s(), p.done_s()), (100.0, 0.0));
        p.start(2, 0.0);
        p.observe(2, 50.0, 30.0);
        assert_eq!(p.done_s(), 30.0);
        p.skip(0);
        assert_eq!((p.total_s(), p.counts()), (90.0, (0, 2)));
    }

    #[test]
    fn the_time_left_plays_the_rest_forward_on_the_workers() {
        // Expectations exact: two workers, 60 and 30 first, then 10 on the
        // one that frees at 30: the sweep ends at 60.
        let mut p = Progress::new(&[run(10.0), run(30.0), run(60.0)], &[2, 1, 0], 2);
        assert_eq!(p.eta(0.0), 60.0);
        p.start(2, 0.0);
        p.start(1, 0.0);
        p.observe(2, 25.0, 15.0);
        p.observe(1, 50.0, 15.0);
        assert!((p.eta(15.0) - 45.0).abs() < 1e-9, "{}", p.eta(15.0));
        // Everything runs twice as slow as expected: the running runs at
        // their own pace, the waiting one scaled by the sweep's.
        let mut slow = Progress::new(&[run(10.0), run(30.0), run(60.0)], &[2, 1, 0], 2);
        slow.start(2, 0.0);
        slow.start(1, 0.0);
        slow.observe(2, 25.0, 30.0);
        slow.observe(1, 50.0, 30.0);
        // Run 1 ends at 60, run 0 then takes 20: 80; run 2 ends at 120.
        assert!((slow.eta(30.0) - 90.0).abs() < 1e-9, "{}", slow.eta(30.0));
        assert_eq!(slow.slowest(30.0).map(|(i, _)| i), Some(2));
        assert!((slow.run_eta(1, 30.0).unwrap() - 30.0).abs() < 1e-9);
        slow.end(1, 60.0);
        slow.start(0, 60.0);
        // Not moved yet: its expectation, scaled by the sweep's 120 s spent
        // on 45 s expected.
        let left = slow.run_eta(0, 60.0).unwrap();
        assert!((left - 10.0 * 120.0 / 45.0).abs() < 1e-9, "{left}");
    }

    #[test]
    fn durations_read_as_people_say_them() {
        assert_eq!(duration_text(42.4), "42 s");
        assert_eq!(duration_text(200.0), "3 min 20 s");
        assert_eq!(duration_text(7500.0), "2 h 05 min");
        assert_eq!(duration_text(-1.0), "0 s");
    }
}
