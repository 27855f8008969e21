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

/// Why parts do not make a campaign's answer.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum MergeError {
    /// No part was given.
    #[error("no parts to merge")]
    NoParts,
    /// A part of another campaign than the first part's.
    #[error("part {part} (shard {}/{}) is of another campaign than part 0", shard[0], shard[1])]
    OtherCampaign {
        /// Its place among the parts given.
        part: usize,
        /// Its `[K, N]`.
        shard: [usize; 2],
    },
    /// A part of a split into another number of parts.
    #[error("part {part} is shard {}/{}, the others are of {parts} parts", shard[0], shard[1])]
    OtherCount {
        /// Its place among the parts given.
        part: usize,
        /// Its `[K, N]`.
        shard: [usize; 2],
        /// The first part's `N`.
        parts: usize,
    },
    /// The shards given are not each of `0..N` once.
    #[error("the parts are shards {shards:?} of {parts}: each of 0..{parts} once is needed")]
    Shards {
        /// The shards given, sorted.
        shards: Vec<usize>,
        /// `N`.
        parts: usize,
    },
    /// The parts' runs do not cover the campaign's runs once each.
    #[error("the parts' runs do not cover the campaign's runs once each")]
    Runs,
}

/// The answer of a whole campaign from all of its parts, in any order: the same, to the bit,
/// as the campaign run on one machine. Parts of different campaigns, a part given twice or one
/// missing are refused.
pub fn merge(mut parts: Vec<CampaignPart>) -> Result<CampaignAnswer, MergeError> {
    let Some(first) = parts.first() else {
        return Err(MergeError::NoParts);
    };
    let (campaign, n) = (first.campaign.clone(), first.shard[1]);
    for (i, p) in parts.iter().enumerate() {
        if p.campaign != campaign {
            return Err(MergeError::OtherCampaign {
                part: i,
                shard: p.shard,
            });
        }
        if p.shard[1] != n {
            return Err(MergeError::OtherCount {
                part: i,
                shard: p.shard,
                parts: n,
            });
        }
    }
    parts.sort_by_key(|p| p.shard[0]);
    let shards: Vec<usize> = parts.iter().map(|p| p.shard[0]).collect();
    if shards != (0..n).collect::<Vec<_>>() {
        return Err(MergeError::Shards { shards, parts: n });
    }
    let runs: Vec<RunAnswer> = parts.into_iter().flat_map(|p| p.runs).collect();
    if runs.iter().enumerate().any(|(i, r)| r.index != i) || runs.len() != campaign.runs {
        return Err(MergeError::Runs);
    }
    Ok(campaign.answer(runs))
}
