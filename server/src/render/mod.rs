//! Writing a result document as JSON, faster than going through serde, for the CLI.
//!
//! After the integration, formatting the numbers is most of a `slosh simulate` process (the 40-s
//! three-tank result holds 104 052 of them). serde_json makes two writes per number (the comma,
//! then the digits) and walks each `[x, y, z]` row as a tuple; [`write_result`] formats the
//! numbers with the same formatter (zmij, shortest round-trip digits) straight into one
//! 64 KiB chunk and hands the writer whole chunks. The bytes are exactly
//! `serde_json::to_writer`'s, which a test holds it to; the service keeps plain serde.

pub mod campaign;
pub mod danger;
pub mod history;
pub mod stability;
pub mod table;
pub mod tank;

use eom_core::solve::simulate::{SimulationResult, SloshTrack};
use std::io::Write;

/// Bytes gathered before they are handed to the writer.
const CHUNK: usize = 64 * 1024;

/// Writes `result` as compact JSON, byte for byte what `serde_json::to_writer` writes.
pub fn write_result(w: &mut impl Write, result: &SimulationResult) -> std::io::Result<()> {
    let mut out = Chunked {
        w,
        buf: Vec::with_capacity(CHUNK + 1024),
        number: zmij::Buffer::new(),
    };
    out.raw(b"{");
    let mut first = true;
    if let Some(name) = &result.name {
        out.key(&mut first, "name");
        out.serde(name)?;
    }
    out.key(&mut first, "t");
    out.scalars(&result.t)?;
    out.key(&mut first, "position");
    out.rows(&result.position)?;
    out.key(&mut first, "velocity");
    out.rows(&result.velocity)?;
    out.key(&mut first, "attitude");
    out.rows(&result.attitude)?;
    out.key(&mut first, "rates");
    out.rows(&result.rates)?;
    out.key(&mut first, "slosh");
    out.raw(b"[");
    for (j, track) in result.slosh.iter().enumerate() {
        if j > 0 {
            out.raw(b",");
        }
        out.track(track)?;
    }
    out.raw(b"]");
    out.key(&mut first, "energy");
    out.scalars(&result.energy)?;
    out.key(&mut first, "angular_momentum");
    out.rows(&result.angular_momentum)?;
    out.key(&mut first, "linear_momentum");
    out.rows(&result.linear_momentum)?;
    out.key(&mut first, "damping_power");
    out.scalars(&result.damping_power)?;
    if !result.gimbal.is_empty() {
        out.key(&mut first, "gimbal");
        out.rows(&result.gimbal)?;
    }
    if !result.attitude_error.is_empty() {
        out.key(&mut first, "attitude_error");
        out.rows(&result.attitude_error)?;
    }
    if !result.tanks.is_empty() {
        out.key(&mut first, "tanks");
        out.serde(&result.tanks)?;
    }
    if let Some(summary) = &result.summary {
        out.key(&mut first, "summary");
        out.serde(summary)?;
    }
    if !result.notes.is_empty() {
        out.key(&mut first, "notes");
        out.serde(&result.notes)?;
    }
    out.raw(b"}");
    out.flush()
}

/// A writer in front of which the output is gathered in [`CHUNK`]s.
struct Chunked<'a, W: Write> {
    w: &'a mut W,
    buf: Vec<u8>,
    number: zmij::Buffer,
}

impl<W: Write> Chunked<'_, W> {
    fn raw(&mut self, bytes: &[u8]) {
        self.buf.extend_from_slice(bytes);
    }

    /// `"name":`, after a comma unless it is the object's first member. The names are this
    /// module's own literals: plain ASCII, nothing to escape.
    fn key(&mut self, first: &mut bool, name: &str) {
        if !std::mem::take(first) {
            self.buf.push(b',');
        }
        self.buf.push(b'"');
        self.buf.extend_from_slice(name.as_bytes());
        self.buf.extend_from_slice(b"\":");
    }

    /// One number as serde_json writes it: shortest round-trip digits, `null` if not finite.
    fn number(&mut self, x: f64) {
        if x.is_finite() {
            let digits = self.number.format_finite(x);
            self.buf.extend_from_slice(digits.as_bytes());
        } else {
            self.buf.extend_from_slice(b"null");
        }
    }

    /// Hands the gathered bytes on once a chunk is full.
    fn spill(&mut self) -> std::io::Result<()> {
        if self.buf.len() >= CHUNK {
            self.flush()?;
        }
        Ok(())
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.w.write_all(&self.buf)?;
        self.buf.clear();
        Ok(())
    }

    /// A value through serde (the name, the summary: small, and with strings to escape).
    fn serde(&mut self, value: &impl serde::Serialize) -> std::io::Result<()> {
        serde_json::to_writer(&mut self.buf, value).map_err(std::io::Error::other)?;
        self.spill()
    }

    fn scalars(&mut self, values: &[f64]) -> std::io::Result<()> {
        self.buf.push(b'[');
        for (k, &x) in values.iter().enumerate() {
            if k > 0 {
                self.buf.push(b',');
            }
            self.number(x);
            self.spill()?;
        }
        self.buf.push(b']');
        Ok(())
    }

    fn rows<const N: usize>(&mut self, rows: &[[f64; N]]) -> std::io::Result<()> {
        self.buf.push(b'[');
        for (k, row) in rows.iter().enumerate() {
            self.buf.extend_from_slice(if k > 0 { b",[" } else { b"[" });
            for (i, &x) in row.iter().enumerate() {
                if i > 0 {
                    self.buf.push(b',');
                }
                self.number(x);
            }
            self.buf.push(b']');
            self.spill()?;
        }
        self.buf.push(b']');
        Ok(())
    }

    fn track(&mut self, track: &SloshTrack) -> std::io::Result<()> {
        let mut first = true;
        self.raw(b"{");
        self.key(&mut first, "label");
        self.serde(&track.label)?;
        self.key(&mut first, "displacement");
        self.rows(&track.displacement)?;
        self.key(&mut first, "velocity");
        self.rows(&track.velocity)?;
        self.key(&mut first, "force");
        self.rows(&track.force)?;
        self.key(&mut first, "moment");
        self.rows(&track.moment)?;
        self.key(&mut first, "point");
        self.rows(&track.point)?;
        self.raw(b"}");
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use eom_core::bundled::LANDER_PITCHOVER;
    use eom_core::document::scenario::Scenario;
    use eom_core::solve::simulate::simulate;

    /// The document is serde's, byte for byte: with and without the optional name and summary,
    /// with no slosh mode at all, and with numbers serde writes as `null`. A field added to the
    /// result and not here would be missing from these bytes.
    #[test]
    fn the_document_is_exactly_what_serde_writes() {
        let mut doc: serde_json::Value = serde_json::from_str(LANDER_PITCHOVER).unwrap();
        doc["duration"] = serde_json::json!(2.0);
        let scenario = Scenario::from_json(&doc.to_string()).unwrap();
        let mut result = simulate(&scenario.validate().unwrap(), None).unwrap();
        result.name = Some("with \"quotes\", ünïcode and a \\ backslash".into());
        result.notes = vec!["a note with \"quotes\"".into()];
        result.gimbal = vec![[0.01, -0.02]; result.t.len()];
        result.attitude_error = vec![[1e-3, 0.0, -2e-3]; result.t.len()];
        assert!(!result.slosh.is_empty() && result.summary.is_some());
        let mut bare = result.clone();
        bare.slosh.clear();
        bare.name = None;
        bare.summary = None;
        bare.t[1] = f64::NAN;
        bare.rates[1][2] = f64::INFINITY;
        bare.energy[0] = -0.0;
        bare.damping_power[0] = 1e-300;
        for r in [&result, &bare] {
            let mut ours = Vec::new();
            write_result(&mut ours, r).unwrap();
            let serde = serde_json::to_vec(r).unwrap();
            assert_eq!(
                String::from_utf8(ours).unwrap(),
                String::from_utf8(serde).unwrap()
            );
        }
    }
}
