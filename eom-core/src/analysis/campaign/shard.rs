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

/// The answer of a whole campaign from all of its parts, in any order: the same, to the bit,
/// as the campaign run on one machine. Parts of different campaigns, a part given twice or one
/// missing are refused.
pub fn merge(mut parts: Vec<CampaignPart>) -> Result<CampaignAnswer, String> {
    let Some(first) = parts.first() else {
        return Err("no parts to merge".into());
    };
    let (campaign, n) = (first.campaign.clone(), first.shard[1]);
    for (i, p) in parts.iter().enumerate() {
        if p.campaign != campaign {
            return Err(format!(
                "part {i} (shard {}/{}) is of another campaign than part 0",
                p.shard[0], p.shard[1]
            ));
        }
        if p.shard[1] != n {
            return Err(format!(
                "part {i} is shard {}/{}, the others are of {n} parts",
                p.shard[0], p.shard[1]
            ));
        }
    }
    parts.sort_by_key(|p| p.shard[0]);
    let shards: Vec<usize> = parts.iter().map(|p| p.shard[0]).collect();
    if shards != (0..n).collect::<Vec<_>>() {
        return Err(format!(
            "the parts are shards {shards:?} of {n}: each of 0..{n} once is needed"
        ));
    }
    let runs: Vec<RunAnswer> = parts.into_iter().flat_map(|p| p.runs).collect();
    if runs.iter().enumerate().any(|(i, r)| r.index != i) || runs.len() != campaign.runs {
        return Err("the parts' runs do not cover the campaign's runs once each".into());
    }
    Ok(campaign.answer(runs))
}
