//! The GIF encoding of the frames: one palette for the whole animation and frames that carry
//! only the pixels that changed (the module doc of [`super`]).

use super::*;

/// The palette index no colour uses: a frame's pixels unchanged since the previous frame.
pub(super) const TRANSPARENT: u8 = 255;

/// The animation's one palette and the map from any RGB colour to its entry.
pub(super) struct Quantizer {
    /// 256 RGB triplets; entry [`TRANSPARENT`] is never drawn.
    pub(super) palette: Vec<u8>,
    /// Per 5-bit-per-channel cell of the RGB cube, its palette index: the nearest entry
    /// (squared RGB distance) to the cell's centre, or the drawing colour that lies in it.
    lut: Vec<u8>,
}

impl Quantizer {
    pub(super) fn new() -> Quantizer {
        // The drawing colours exactly, 64 greys (anti-aliased dark text on white) and a
        // 5 × 5 × 5 colour cube for the rest (blended edges).
        let mut colours: Vec<[u8; 3]> = vec![[255, 255, 255], [0, 0, 0]];
        let named = [
            TIP_COLOR,
            LINK_COLOR,
            GHOST_COLOR,
            PAYLOAD_COLOR,
            STOP_COLOR,
            HUB_FILL,
            LINK_FILL,
            OUTLINE,
            STRIP_FRAME,
            STRIP_ZERO,
            TEXT_GREY,
        ];
        let exact: Vec<[u8; 3]> = named
            .iter()
            .chain(&STRIP_COLORS)
            .map(|c| [c.0, c.1, c.2])
            .collect();
        colours.extend(&exact);
        colours.extend((0..64).map(|i| {
            let g = (i * 255 / 63) as u8;
            [g, g, g]
        }));
        for r in 0..5 {
            for g in 0..5 {
                for b in 0..5 {
                    colours.push([r * 255 / 4, g * 255 / 4, b * 255 / 4].map(|v| v as u8));
                }
            }
        }
        let mut seen = std::collections::HashSet::new();
        colours.retain(|c| seen.insert(*c));
        colours.truncate(TRANSPARENT as usize);
        let mut palette: Vec<u8> = colours.iter().flatten().copied().collect();
        palette.resize(256 * 3, 0);
        let cell = |c: [u8; 3]| {
            ((c[0] as usize >> 3) << 10) | ((c[1] as usize >> 3) << 5) | (c[2] as usize >> 3)
        };
        let mut lut: Vec<u8> = (0..32 * 32 * 32)
            .map(|i: usize| {
                let centre = [(i >> 10) & 31, (i >> 5) & 31, i & 31].map(|v| (v * 8 + 4) as i32);
                let d = |c: &[u8; 3]| {
                    (0..3)
                        .map(|k| (i32::from(c[k]) - centre[k]).pow(2))
                        .sum::<i32>()
                };
                let mut best = 0;
                for (k, c) in colours.iter().enumerate() {
                    if d(c) < d(&colours[best]) {
                        best = k;
                    }
                }
                best as u8
            })
            .collect();
        for c in [[255, 255, 255], [0, 0, 0]].iter().chain(&exact) {
            lut[cell(*c)] = colours.iter().position(|x| x == c).expect("kept") as u8;
        }
        Quantizer { palette, lut }
    }

    #[inline]
    pub(super) fn index(&self, p: &[u8]) -> u8 {
        self.lut[((p[0] as usize >> 3) << 10) | ((p[1] as usize >> 3) << 5) | (p[2] as usize >> 3)]
    }
}

pub(super) fn quantizer() -> &'static Quantizer {
    static Q: std::sync::OnceLock<Quantizer> = std::sync::OnceLock::new();
    Q.get_or_init(Quantizer::new)
}

/// Writes frames that carry only what changed: the rectangle around the pixels whose palette
/// index differs from the previous frame, with the unchanged ones in it transparent (the
/// previous frame is kept under it). The first frame is whole.
pub(super) struct GifWriter {
    width: usize,
    height: usize,
    /// The previous frame's palette indices (`None` before the first).
    shown: Option<Vec<u8>>,
    next: Vec<u8>,
}

impl GifWriter {
    pub(super) fn new(width: usize, height: usize) -> GifWriter {
        GifWriter {
            width,
            height,
            shown: None,
            next: vec![0; width * height],
        }
    }

    /// Encodes the RGB frame `rgb` (width × height × 3), shown for 1/[`FPS`] s.
    pub(super) fn push<W: std::io::Write>(
        &mut self,
        enc: &mut gif::Encoder<W>,
        rgb: &[u8],
    ) -> std::result::Result<(), gif::EncodingError> {
        let q = quantizer();
        for (d, p) in self.next.iter_mut().zip(rgb.chunks_exact(3)) {
            *d = q.index(p);
        }
        let w = self.width;
        let (mut x0, mut x1, mut y0, mut y1) = (w, 0, self.height, 0);
        let buffer: Vec<u8> = match &self.shown {
            None => {
                (x0, x1, y0, y1) = (0, w - 1, 0, self.height - 1);
                self.next.clone()
            }
            Some(prev) => {
                for (y, (a, b)) in prev
                    .chunks_exact(w)
                    .zip(self.next.chunks_exact(w))
                    .enumerate()
                {
                    if let Some(l) = a.iter().zip(b).position(|(p, n)| p != n) {
                        let r = w
                            - 1
                            - a.iter()
                                .zip(b)
                                .rev()
                                .position(|(p, n)| p != n)
                                .expect("one differs");
                        (x0, x1, y0, y1) = (x0.min(l), x1.max(r), y0.min(y), y1.max(y));
                    }
                }
                if x0 > x1 {
                    // Nothing changed: one transparent pixel carries the frame's time.
                    (x0, x1, y0, y1) = (0, 0, 0, 0);
                }
                let mut out = Vec::with_capacity((x1 - x0 + 1) * (y1 - y0 + 1));
                for y in y0..=y1 {
                    let row = y * w;
                    out.extend((x0..=x1).map(|x| {
                        let n = self.next[row + x];
                        if n == prev[row + x] {
                            TRANSPARENT
                        } else {
                            n
                        }
                    }));
                }
                out
            }
        };
        let frame = gif::Frame {
            delay: (100 / FPS) as u16,
            dispose: gif::DisposalMethod::Keep,
            transparent: self.shown.is_some().then_some(TRANSPARENT),
            left: x0 as u16,
            top: y0 as u16,
            width: (x1 - x0 + 1) as u16,
            height: (y1 - y0 + 1) as u16,
            buffer: std::borrow::Cow::Owned(buffer),
            ..gif::Frame::default()
        };
        enc.write_frame(&frame)?;
        match &mut self.shown {
            Some(prev) => prev.copy_from_slice(&self.next),
            None => self.shown = Some(self.next.clone()),
        }
        Ok(())
    }
}
