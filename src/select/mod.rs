//! Pose-selection strategies behind one trait: the paper's genetic algorithm ([`ga`]),
//! DETMAX exchange ([`detmax`]), greedy forward selection ([`greedy`]), random sets
//! ([`random`]), the hybrid GA + exchange ([`hybrid`]) and multi-start exchange
//! ([`exchange`]); the rank-r updates and bounds that
//! exchange and greedy share live in one leaf module (`update`).
//!
//! Every strategy takes a candidate pool ([`InfoPool`]), a set size L, an index and a seed,
//! and returns the chosen pool rows, their index value and a history. The same seed gives
//! the same selection and history (but for the wall-clock `elapsed_s` column) whatever the
//! number of threads: random draws happen on one thread, parallel work is pure.

mod batch;
pub mod detmax;
pub mod exchange;
pub mod ga;
pub mod greedy;
pub mod hybrid;
pub mod random;
mod update;

use crate::observability::{Index, InfoPool, Workspace};
use rayon::prelude::*;

/// Errors of pose selection.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum SelectError {
    #[error("the candidate pool has {pool} poses, fewer than the {size} poses per set requested")]
    PoolTooSmall { pool: usize, size: usize },
    #[error(
        "{size} poses give {rows} equations, fewer than the {params} identifiable parameters: choose at least {min} poses per set"
    )]
    NotIdentifiable {
        size: usize,
        rows: usize,
        params: usize,
        min: usize,
    },
    #[error("unknown selection strategy '{0}': use ga, detmax, greedy, random, hybrid or exchange")]
    UnknownStrategy(String),
    #[error("invalid selection parameter '{name}': {message}")]
    InvalidParameter { name: &'static str, message: String },
}

/// One history row: a GA generation, or an exchange step of DETMAX / greedy.
#[derive(Clone, Debug, PartialEq)]
pub struct GenerationRecord {
    pub generation: usize,
    pub best: f64,
    pub mean: f64,
    pub worst: f64,
    /// Cumulative number of index evaluations so far.
    pub evaluations: u64,
    /// Wall time since the start of the selection (s); the one non-deterministic column.
    pub elapsed_s: f64,
}

/// Result of a selection.
#[derive(Clone, Debug, PartialEq)]
pub struct Selection {
    pub strategy: &'static str,
    pub index: Index,
    /// Chosen pool rows, sorted ascending.
    pub set: Vec<usize>,
    pub value: f64,
    pub history: Vec<GenerationRecord>,
    pub evaluations: u64,
}

/// A selection strategy.
pub trait Selector: Sync {
    fn name(&self) -> &'static str;
    /// Chooses `size` distinct poses of `pool` maximising `index`: the request checked
    /// ([`check_request`]), then the strategy's own [`Selector::choose`].
    fn select(
        &self,
        pool: &InfoPool,
        size: usize,
        index: Index,
        seed: u64,
    ) -> Result<Selection, SelectError> {
        check_request(pool, size)?;
        self.choose(pool, size, index, seed)
    }
    /// The strategy itself, on a request [`check_request`] accepted.
    fn choose(&self, pool: &InfoPool, size: usize, index: Index, seed: u64)
    -> Result<Selection, SelectError>;
}

/// Checks that a set of `size` poses can be chosen from `pool` and can be identifiable.
pub fn check_request(pool: &InfoPool, size: usize) -> Result<(), SelectError> {
    if pool.len() < size {
        return Err(SelectError::PoolTooSmall {
            pool: pool.len(),
            size,
        });
    }
    if pool.rows * size < pool.m {
        return Err(SelectError::NotIdentifiable {
            size,
            rows: pool.rows * size,
            params: pool.m,
            min: pool.m.div_ceil(pool.rows.max(1)),
        });
    }
    Ok(())
}

/// The whole pool as the selection (a pool no larger than the set asked for: nothing to
/// choose), with its index value; `strategy` is "all".
pub fn whole_pool(pool: &InfoPool, index: Index) -> Selection {
    let set: Vec<usize> = (0..pool.len()).collect();
    let value = pool.index_of(&set, index, &mut Workspace::new(pool.m));
    Selection {
        strategy: "all",
        index,
        set,
        value,
        history: Vec::new(),
        evaluations: 1,
    }
}

/// Per-pose contribution: index(set) − index(set without the pose), and the rank of each
/// pose in the set by contribution (1 = most important). Returned in the order of `set`.
pub fn contributions(pool: &InfoPool, set: &[usize], index: Index) -> Vec<(f64, usize)> {
    let mut ws = Workspace::new(pool.m);
    let full = pool.index_of(set, index, &mut ws);
    let contrib: Vec<f64> = (0..set.len())
        .into_par_iter()
        .map_init(
            || Workspace::new(pool.m),
            |ws, i| {
                let rest: Vec<usize> = set
                    .iter()
                    .enumerate()
                    .filter(|(j, _)| *j != i)
                    .map(|(_, p)| *p)
                    .collect();
                full - pool.index_of(&rest, index, ws)
            },
        )
        .collect();
    let mut order: Vec<usize> = (0..set.len()).collect();
    order.sort_by(|&a, &b| contrib[b].total_cmp(&contrib[a]).then(a.cmp(&b)));
    let mut rank = vec![0; set.len()];
    for (r, &i) in order.iter().enumerate() {
        rank[i] = r + 1;
    }
    contrib.into_iter().zip(rank).collect()
}

/// A selection strategy by name.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Strategy {
    Ga,
    Detmax,
    Greedy,
    Random,
    Hybrid,
    Exchange,
}

impl Strategy {
    pub const ALL: [Strategy; 6] = [
        Strategy::Ga,
        Strategy::Detmax,
        Strategy::Greedy,
        Strategy::Random,
        Strategy::Hybrid,
        Strategy::Exchange,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Strategy::Ga => "ga",
            Strategy::Detmax => "detmax",
            Strategy::Greedy => "greedy",
            Strategy::Random => "random",
            Strategy::Hybrid => "hybrid",
            Strategy::Exchange => "exchange",
        }
    }

    /// The selector: `ga` as given (the GA settings are parameters), the others with their
    /// defaults.
    pub fn selector(self, ga: &ga::Ga) -> Box<dyn Selector> {
        match self {
            Strategy::Ga => Box::new(ga.clone()),
            Strategy::Detmax => Box::new(detmax::Detmax::default()),
            Strategy::Greedy => Box::new(greedy::Greedy),
            Strategy::Random => Box::new(random::RandomSet),
            Strategy::Hybrid => Box::new(hybrid::Hybrid::default()),
            Strategy::Exchange => Box::new(exchange::Exchange::default()),
        }
    }
}

impl std::str::FromStr for Strategy {
    type Err = SelectError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Strategy::ALL
            .into_iter()
            .find(|x| x.name().eq_ignore_ascii_case(s))
            .ok_or_else(|| SelectError::UnknownStrategy(s.to_string()))
    }
}

/// Parses a strategy name into a selector with default parameters.
pub fn strategy_by_name(name: &str) -> Result<Box<dyn Selector>, SelectError> {
    Ok(name.parse::<Strategy>()?.selector(&ga::Ga::paper()))
}

/// Membership stamps over pool rows: O(1) "is p in the current set" without clearing.
pub(crate) struct Stamp {
    marks: Vec<u32>,
    current: u32,
}

impl Stamp {
    pub(crate) fn new(n: usize) -> Self {
        Stamp {
            marks: vec![0; n],
            current: 0,
        }
    }
    /// Starts a new empty set.
    pub(crate) fn clear(&mut self) {
        self.current = self.current.wrapping_add(1);
        if self.current == 0 {
            self.marks.fill(0);
            self.current = 1;
        }
    }
    pub(crate) fn insert(&mut self, p: usize) {
        self.marks[p] = self.current;
    }
    pub(crate) fn remove(&mut self, p: usize) {
        self.marks[p] = 0;
    }
    pub(crate) fn contains(&self, p: usize) -> bool {
        self.marks[p] == self.current
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::observability::ColumnScaling;
    use crate::testkit::pool;

    #[test]
    fn bad_requests_are_rejected() {
        let p = pool(10, 1);
        assert_eq!(
            check_request(&p, 20),
            Err(SelectError::PoolTooSmall { pool: 10, size: 20 })
        );
        let err = check_request(&p, 5).unwrap_err();
        assert!(matches!(
            err,
            SelectError::NotIdentifiable {
                size: 5,
                rows: 30,
                params: 34,
                min: 6
            }
        ));
        assert!(err.to_string().contains("at least 6 poses"));
        assert!(strategy_by_name("annealing").is_err());
        for s in ["ga", "detmax", "greedy", "random", "hybrid", "exchange"] {
            assert!(strategy_by_name(s).unwrap().select(&p, 20, Index::O1, 1).is_err());
        }
    }

    #[test]
    fn every_strategy_selects_on_every_kind() {
        use crate::measurement::kinds;
        use crate::testkit::kind_pool;
        let small_ga = ga::Ga {
            population: 30,
            generations: 15,
            ..ga::Ga::paper()
        };
        for kind in kinds::BUILTIN {
            let p = kind_pool(kind, 80, 21, ColumnScaling::None);
            let mut ws = Workspace::new(p.m);
            let l = 15;
            for strategy in Strategy::ALL {
                for idx in [Index::O1, Index::O2] {
                    let s = strategy.selector(&small_ga).select(&p, l, idx, 5).unwrap();
                    let mut set = s.set.clone();
                    set.dedup();
                    assert_eq!(set.len(), l, "{kind} {} {idx}", strategy.name());
                    let direct = p.index_of(&s.set, idx, &mut ws);
                    assert!(
                        s.value > 0.0 && (s.value - direct).abs() <= 1e-9 * s.value,
                        "{kind} {} {idx}: {} vs {direct}",
                        strategy.name(),
                        s.value
                    );
                }
            }
        }
        // 3 rows per point pose: 31 parameters need 11 poses.
        let p = kind_pool(kinds::POINT, 20, 1, ColumnScaling::None);
        assert!(matches!(
            check_request(&p, 10),
            Err(SelectError::NotIdentifiable {
                rows: 30,
                min: 11,
                ..
            })
        ));
    }

    #[test]
    fn contributions_rank_every_pose() {
        let p = pool(60, 2);
        let set: Vec<usize> = (0..20).collect();
        let c = contributions(&p, &set, Index::O1);
        let mut ranks: Vec<usize> = c.iter().map(|x| x.1).collect();
        ranks.sort();
        assert_eq!(ranks, (1..=20).collect::<Vec<_>>());
        let best = c.iter().find(|x| x.1 == 1).unwrap().0;
        assert!(c.iter().all(|x| x.0 <= best));
    }
}
