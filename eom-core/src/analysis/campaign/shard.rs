//! Campaigns larger than one machine: a shard runs a contiguous range of run indices and
//! writes a part; [`merge`] joins the parts into the answer one machine gives, to the bit (run
//! `i` draws from `(seed, i)` alone, and the answer is computed from the runs in index order).

use super::{CampaignAnswer, CampaignDocument, RunAnswer};
use serde::{Deserialize, Serialize};

/// One shard's runs (`slosh monte-carlo --shard K/N`), with the campaign it is part of, for
/// [`merge`].
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CampaignPart {
    /// The whole campaign document.
    pub campaign: CampaignDocument,
    /// `[K, N]`: the K-th of N parts.
    pub shard: [usize; 2],
    /// The part's runs, in index order.
    pub runs: Vec<RunAnswer>,
}

/// Why parts do not make a campaign's answer. Each names the parts by the names given to
/// [`merge_named`] (their files), and the runs at stake by index, so that the shard to run
/// again is plain.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum MergeError {
    /// No part was given.
    #[error("no parts to merge")]
    NoParts,
    /// A part of another campaign than the first part's.
    #[error("{part} (shard {}/{}) is of another campaign than {first}", shard[0], shard[1])]
    OtherCampaign {
        /// Its name.
        part: String,
        /// Its `[K, N]`.
        shard: [usize; 2],
        /// The first part's name.
        first: String,
    },
    /// A part of a split into another number of parts, or a shard `K ≥ N`.
    #[error("{part} is shard {}/{}, {first} is of {parts} parts", shard[0], shard[1])]
    OtherCount {
        /// Its name.
        part: String,
        /// Its `[K, N]`.
        shard: [usize; 2],
        /// The first part's name.
        first: String,
        /// The first part's `N`.
        parts: usize,
    },
    /// Shards not given: their runs would be missing from the answer.
    #[error("runs {} are missing ({}): run {} again and merge", Runs(runs), Shards(shards, *parts), Reruns(shards, *parts))]
    Missing {
        /// The missing runs' indices.
        runs: Vec<usize>,
        /// The shards `K` not given.
        shards: Vec<usize>,
        /// `N`.
        parts: usize,
    },
    /// A shard given more than once: its runs would count twice.
    #[error("runs {} (shard {shard}/{parts}) are given twice, in {} and {}: give each shard once", Runs(runs), names[0], names[1])]
    Duplicated {
        /// The shard's runs.
        runs: Vec<usize>,
        /// Its `K`.
        shard: usize,
        /// `N`.
        parts: usize,
        /// The parts that hold it.
        names: Vec<String>,
    },
    /// A part whose runs are not its shard's, each once and in order (cut short, or edited).
    #[error("{part} (shard {}/{}) should hold runs {}{}{}: run its shard again", shard[0], shard[1], Runs(expected), Listed(" and misses ", missing), Listed(", and holds ", extra))]
    PartRuns {
        /// Its name.
        part: String,
        /// Its `[K, N]`.
        shard: [usize; 2],
        /// The runs of its shard.
        expected: Vec<usize>,
        /// Those it does not hold.
        missing: Vec<usize>,
        /// Runs it holds that are not its shard's, or twice, or out of order.
        extra: Vec<usize>,
    },
}

/// Run indices as ranges: `0-3, 7, 9-12` (the first [`LISTED_RANGES`], then how many more).
struct Runs<'a>(&'a [usize]);

/// Most ranges of run indices a message lists.
const LISTED_RANGES: usize = 8;

impl std::fmt::Display for Runs<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mut ranges: Vec<(usize, usize)> = Vec::new();
        for &i in self.0 {
            match ranges.last_mut() {
                Some((_, end)) if *end + 1 == i => *end = i,
                _ => ranges.push((i, i)),
            }
        }
        if ranges.is_empty() {
            return f.write_str("none");
        }
        for (n, (a, b)) in ranges.iter().take(LISTED_RANGES).enumerate() {
            let sep = if n == 0 { "" } else { ", " };
            if a == b {
                write!(f, "{sep}{a}")?;
            } else {
                write!(f, "{sep}{a}-{b}")?;
            }
        }
        match ranges.len().checked_sub(LISTED_RANGES) {
            Some(more) if more > 0 => write!(f, " and {more} more ranges"),
            _ => Ok(()),
        }
    }
}

/// `prefix` and the runs, or nothing when there are none.
struct Listed<'a>(&'a str, &'a [usize]);

impl std::fmt::Display for Listed<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.1 {
            [] => Ok(()),
            runs => write!(f, "{}{}", self.0, Runs(runs)),
        }
    }
}

/// `shards 1/4 and 3/4`.
struct Shards<'a>(&'a [usize], usize);

impl std::fmt::Display for Shards<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let n = self.1;
        let listed: Vec<String> = self.0.iter().map(|k| format!("{k}/{n}")).collect();
        let word = if listed.len() == 1 { "shard" } else { "shards" };
        write!(f, "{word} {} not given", listed.join(", "))
    }
}

/// `--shard 1/4, --shard 3/4`.
struct Reruns<'a>(&'a [usize], usize);

impl std::fmt::Display for Reruns<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let n = self.1;
        let listed: Vec<String> = self
            .0
            .iter()
            .map(|k| format!("`--shard {k}/{n}`"))
            .collect();
        f.write_str(&listed.join(", "))
    }
}

/// The answer of a whole campaign from all of its parts, in any order: the same, to the bit,
/// as the campaign run on one machine. Parts of different campaigns, a shard given twice or one
/// missing, and a part whose runs are not its shard's are refused, naming the runs; the parts
/// are named by their place (`part 2`) — [`merge_named`] names them by file.
pub fn merge(parts: Vec<CampaignPart>) -> Result<CampaignAnswer, MergeError> {
    merge_named(
        (parts.into_iter().enumerate())
            .map(|(i, p)| (format!("part {i}"), p))
            .collect(),
    )
}

/// [`merge`], each part with the name its errors call it by (its file).
pub fn merge_named(parts: Vec<(String, CampaignPart)>) -> Result<CampaignAnswer, MergeError> {
    join(parts).map(|(campaign, runs)| campaign.answer(runs))
}

/// The campaign and all of its runs in index order, from its named parts (what [`merge_named`]
/// answers from; a per-run table is written from the runs before the answer drops them).
pub fn join(
    parts: Vec<(String, CampaignPart)>,
) -> Result<(CampaignDocument, Vec<RunAnswer>), MergeError> {
    let Some((first, head)) = parts.first() else {
        return Err(MergeError::NoParts);
    };
    let (campaign, n) = (head.campaign.clone(), head.shard[1]);
    let mut by_shard: Vec<Vec<(String, Vec<RunAnswer>)>> = vec![Vec::new(); n];
    for (name, p) in &parts {
        if p.campaign != campaign {
            return Err(MergeError::OtherCampaign {
                part: name.clone(),
                shard: p.shard,
                first: first.clone(),
            });
        }
        if p.shard[1] != n || p.shard[0] >= n {
            return Err(MergeError::OtherCount {
                part: name.clone(),
                shard: p.shard,
                first: first.clone(),
                parts: n,
            });
        }
    }
    for (name, p) in parts {
        by_shard[p.shard[0]].push((name, p.runs));
    }
    let missing: Vec<usize> = (0..n).filter(|&k| by_shard[k].is_empty()).collect();
    if !missing.is_empty() {
        return Err(MergeError::Missing {
            runs: (missing.iter())
                .flat_map(|&k| campaign.shard_range(k, n))
                .collect(),
            shards: missing,
            parts: n,
        });
    }
    if let Some(k) = (0..n).find(|&k| by_shard[k].len() > 1) {
        return Err(MergeError::Duplicated {
            runs: campaign.shard_range(k, n).collect(),
            shard: k,
            parts: n,
            names: by_shard[k].iter().map(|(name, _)| name.clone()).collect(),
        });
    }
    let mut runs = Vec::with_capacity(campaign.runs);
    for (k, mut given) in by_shard.into_iter().enumerate() {
        let (name, part) = given.pop().expect("one part per shard, checked above");
        let expected: Vec<usize> = campaign.shard_range(k, n).collect();
        let held: Vec<usize> = part.iter().map(|r| r.index).collect();
        if held != expected {
            return Err(MergeError::PartRuns {
                part: name,
                shard: [k, n],
                missing: (expected.iter())
                    .filter(|i| !held.contains(i))
                    .copied()
                    .collect(),
                extra: in_excess(&held, &expected),
                expected,
            });
        }
        runs.extend(part);
    }
    Ok((campaign, runs))
}

/// The indices of `held` past `expected`: not in it, or again, or out of its order.
fn in_excess(held: &[usize], expected: &[usize]) -> Vec<usize> {
    let mut next = expected.iter().peekable();
    let mut extra = Vec::new();
    for &i in held {
        if next.peek() == Some(&&i) {
            next.next();
        } else {
            extra.push(i);
        }
    }
    extra
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeMap;

    /// A ten-run campaign (never run here: its parts are made up, each run's metric its index).
    fn campaign() -> CampaignDocument {
        let scenario = serde_json::from_str(crate::bundled::LANDER_PITCHOVER).unwrap();
        CampaignDocument {
            scenario,
            runs: 10,
            seed: 1,
            dispersions: Vec::new(),
            analogies: Vec::new(),
            output: None,
        }
    }

    fn run(index: usize) -> RunAnswer {
        RunAnswer {
            index,
            status: "ok".into(),
            reason: None,
            failure: None,
            inputs: BTreeMap::new(),
            metrics: BTreeMap::from([("peak_rate".to_string(), index as f64)]),
            series: BTreeMap::new(),
            histories: BTreeMap::new(),
        }
    }

    /// Shard `k` of 4 (runs 0-1, 2-4, 5-6, 7-9), named by its file.
    fn part(k: usize) -> (String, CampaignPart) {
        let c = campaign();
        let runs = c.shard_range(k, 4).map(run).collect();
        let part = CampaignPart {
            campaign: c,
            shard: [k, 4],
            runs,
        };
        (format!("part-{k}.json"), part)
    }

    #[test]
    fn parts_in_any_order_give_every_run_once_in_order() {
        let answer = merge_named([2, 0, 3, 1].map(part).into()).unwrap();
        let indices: Vec<usize> = answer.runs.iter().map(|r| r.index).collect();
        assert_eq!(indices, (0..10).collect::<Vec<_>>());
        assert_eq!(answer.statistics["peak_rate"].count, 10);
        assert_eq!(answer, campaign().answer((0..10).map(run).collect()));
    }

    #[test]
    fn a_missing_shard_names_its_runs_and_the_shard_to_run_again() {
        let e = merge_named([0, 1, 3].map(part).into()).unwrap_err();
        assert_eq!(
            e.to_string(),
            "runs 5-6 are missing (shard 2/4 not given): run `--shard 2/4` again and merge"
        );
        let e = merge_named(vec![part(1)]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "runs 0-1, 5-9 are missing (shards 0/4, 2/4, 3/4 not given): run `--shard 0/4`, \
             `--shard 2/4`, `--shard 3/4` again and merge"
        );
    }

    #[test]
    fn a_shard_given_twice_names_its_runs_and_both_files() {
        let mut again = part(1);
        again.0 = "rerun/part-1.json".into();
        let e = merge_named(vec![part(0), part(1), part(2), part(3), again]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "runs 2-4 (shard 1/4) are given twice, in part-1.json and rerun/part-1.json: give each shard once"
        );
    }

    #[test]
    fn a_part_cut_short_or_edited_names_what_it_misses_and_holds() {
        let mut short = part(3);
        short.1.runs.pop();
        let e = merge_named(vec![part(0), part(1), part(2), short]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "part-3.json (shard 3/4) should hold runs 7-9 and misses 9: run its shard again"
        );
        let mut stray = part(0);
        stray.1.runs.push(run(5));
        let e = merge_named(vec![stray, part(1), part(2), part(3)]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "part-0.json (shard 0/4) should hold runs 0-1, and holds 5: run its shard again"
        );
    }

    #[test]
    fn parts_of_another_campaign_or_split_are_refused_by_name() {
        let mut other = part(1);
        other.1.campaign.seed = 2;
        let e = merge_named(vec![part(0), other]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "part-1.json (shard 1/4) is of another campaign than part-0.json"
        );
        let mut split = part(1);
        split.1.shard = [1, 5];
        let e = merge_named(vec![part(0), split]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "part-1.json is shard 1/5, part-0.json is of 4 parts"
        );
        assert_eq!(merge(Vec::new()).unwrap_err(), MergeError::NoParts);
    }

    #[test]
    fn long_lists_of_runs_are_cut_to_their_first_ranges() {
        let odd: Vec<usize> = (0..40).map(|i| 2 * i + 1).collect();
        assert_eq!(
            Runs(&odd).to_string(),
            "1, 3, 5, 7, 9, 11, 13, 15 and 32 more ranges"
        );
        assert_eq!(Runs(&[]).to_string(), "none");
    }
}
