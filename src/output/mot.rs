//! An image sequence's ground truth in the MOTChallenge format, beside its `coco.json`:
//! `gt/gt.txt` (one line per vehicle per frame: `frame,id,x,y,w,h,consider,class,visibility`)
//! and `seqinfo.ini`, so that the usual tracking scorers (TrackEval, py-motmetrics) score a
//! tracker's output against it.
//!
//! - frames count from 1, as MOTChallenge's do: frame n is image `{n − 1:06}.png`;
//! - track ids: target i is `i + 1`, distractor d is `DISTRACTOR_TRACK_BASE + d + 1`;
//! - the box is the vehicle's whole projected box (what MOTChallenge's ground truth boxes are,
//!   hidden parts included), in pixels from the top-left corner;
//! - `consider` is 1 when some pixel of the vehicle is seen in the id image, 0 when it is wholly
//!   hidden (scorers drop those lines); `class` is 3, MOTChallenge's car; `visibility` is the
//!   seen share of the box's projected hull, as `coco.json`'s `visible_fraction`.

use std::fmt::Write;

/// Distractor d's track id is this + d + 1 (targets' ids stay below it).
pub const DISTRACTOR_TRACK_BASE: u64 = 1000;

/// MOTChallenge's class of a car.
pub const CAR_CLASS: u32 = 3;

/// One vehicle in one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotRow {
    /// The frame (from 1).
    pub frame: u64,
    /// The track id.
    pub track: u64,
    /// Left, top, width, height (px).
    pub bbox: [f64; 4],
    /// Some of it is seen.
    pub consider: bool,
    /// The seen share, 0 to 1.
    pub visibility: f64,
}

/// A sequence's ground truth so far.
#[derive(Debug, Default)]
pub struct MotSequence {
    rows: Vec<MotRow>,
    frames: u64,
    size: (u32, u32),
    times_s: Vec<f64>,
}

/// The track id of target (or distractor) `index`.
pub fn track_id(index: usize, distractor: bool) -> u64 {
    let base = if distractor { DISTRACTOR_TRACK_BASE } else { 0 };
    base + index as u64 + 1
}

impl MotSequence {
    /// Starts the next frame (`width` × `height` px, at `t_s`); returns its number.
    pub fn next_frame(&mut self, width: u32, height: u32, t_s: f64) -> u64 {
        self.frames += 1;
        self.size = (width, height);
        if self.times_s.len() < 2 {
            self.times_s.push(t_s);
        }
        self.frames
    }

    /// Adds a vehicle's line.
    pub fn add(&mut self, row: MotRow) {
        self.rows.push(row);
    }

    /// `gt/gt.txt`.
    pub fn gt_txt(&self) -> String {
        let mut out = String::new();
        for r in &self.rows {
            let [x, y, w, h] = r.bbox;
            // Writing to a String cannot fail.
            let _ = writeln!(
                out,
                "{},{},{:.3},{:.3},{:.3},{:.3},{},{},{:.4}",
                r.frame,
                r.track,
                x,
                y,
                w,
                h,
                u8::from(r.consider),
                CAR_CLASS,
                r.visibility
            );
        }
        out
    }

    /// `seqinfo.ini` for the sequence called `name`; the frame rate from its first two frames.
    pub fn seqinfo(&self, name: &str) -> String {
        let rate = match self.times_s[..] {
            [a, b] if b > a => 1.0 / (b - a),
            _ => 1.0,
        };
        format!(
            "[Sequence]\nname={name}\nimDir=.\nframeRate={}\nseqLength={}\nimWidth={}\nimHeight={}\nimExt=.png\n",
            (rate * 1000.0).round() / 1000.0,
            self.frames,
            self.size.0,
            self.size.1
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_and_seqinfo_read_as_motchallenge_writes_them() {
        let mut s = MotSequence::default();
        for (k, t) in [0.0, 0.1, 0.2].into_iter().enumerate() {
            let f = s.next_frame(64, 48, t);
            assert_eq!(f, k as u64 + 1);
            s.add(MotRow {
                frame: f,
                track: track_id(0, false),
                bbox: [1.0, 2.5, 10.0, 4.25],
                consider: k != 1,
                visibility: 0.5,
            });
        }
        s.add(MotRow {
            frame: 3,
            track: track_id(4, true),
            bbox: [-3.0, 0.0, 8.0, 8.0],
            consider: true,
            visibility: 1.0,
        });
        let gt = s.gt_txt();
        let lines: Vec<&str> = gt.lines().collect();
        assert_eq!(lines[0], "1,1,1.000,2.500,10.000,4.250,1,3,0.5000");
        assert_eq!(lines[1], "2,1,1.000,2.500,10.000,4.250,0,3,0.5000");
        assert_eq!(lines[3], "3,1005,-3.000,0.000,8.000,8.000,1,3,1.0000");
        let info = s.seqinfo("uav0");
        assert!(
            info.contains("frameRate=10\n") && info.contains("seqLength=3\n"),
            "{info}"
        );
        assert!(info.contains("imWidth=64\nimHeight=48\n"), "{info}");
    }
}
