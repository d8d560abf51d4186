//! Screenshots for the viewer and report tests: finding the programs, taking the shot,
//! reading the PNG, and measuring what is drawn inside a rectangle.

use std::path::{Path, PathBuf};
use std::process::Command;

/// An RGB image.
pub struct Image {
    pub w: usize,
    pub h: usize,
    pub rgb: Vec<[u8; 3]>,
}

impl Image {
    pub fn read(path: &Path) -> Image {
        let f = std::fs::File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let mut dec = png::Decoder::new(std::io::BufReader::new(f));
        dec.set_transformations(png::Transformations::EXPAND | png::Transformations::STRIP_16);
        let mut r = dec.read_info().expect("png header");
        let mut buf = vec![0; r.output_buffer_size().expect("png size")];
        let info = r.next_frame(&mut buf).expect("png frame");
        let ch = info.color_type.samples();
        let (w, h) = (info.width as usize, info.height as usize);
        let rgb = (0..w * h)
            .map(|i| {
                let p = &buf[i * ch..i * ch + ch];
                if ch >= 3 {
                    [p[0], p[1], p[2]]
                } else {
                    [p[0], p[0], p[0]]
                }
            })
            .collect();
        Image { w, h, rgb }
    }

    pub fn at(&self, x: usize, y: usize) -> [u8; 3] {
        self.rgb[y * self.w + x]
    }

    /// Bounding box (x0, y0, x1, y1) of the pixels of exactly `c`, with their count.
    pub fn bbox_of(&self, c: [u8; 3]) -> Option<((usize, usize, usize, usize), usize)> {
        let (mut x0, mut y0, mut x1, mut y1, mut n) = (usize::MAX, usize::MAX, 0, 0, 0);
        for y in 0..self.h {
            for x in 0..self.w {
                if self.at(x, y) == c {
                    x0 = x0.min(x);
                    y0 = y0.min(y);
                    x1 = x1.max(x);
                    y1 = y1.max(y);
                    n += 1;
                }
            }
        }
        (n > 0).then_some(((x0, y0, x1, y1), n))
    }

    /// Inside (x0, y0, x1, y1): the fraction of pixels farther than `tol` from `bg`, and the
    /// number of "coloured" pixels (channel spread above 60: data, not grey text or axes).
    pub fn content(&self, r: (usize, usize, usize, usize), bg: [u8; 3], tol: i32) -> (f64, usize) {
        let (mut diff, mut colored, mut all) = (0usize, 0usize, 0usize);
        for y in r.1..=r.3.min(self.h - 1) {
            for x in r.0..=r.2.min(self.w - 1) {
                let p = self.at(x, y);
                all += 1;
                let d = (0..3)
                    .map(|i| (p[i] as i32 - bg[i] as i32).abs())
                    .max()
                    .unwrap_or(0);
                if d > tol {
                    diff += 1;
                }
                let (mx, mn) = (p.iter().max().unwrap(), p.iter().min().unwrap());
                if (*mx as i32 - *mn as i32) > 60 {
                    colored += 1;
                }
            }
        }
        (diff as f64 / all.max(1) as f64, colored)
    }

    /// Pixels of the viewer's red error icon (about rgb(236, 0, 79)) in the rectangle.
    pub fn red_pixels(&self, r: (usize, usize, usize, usize)) -> usize {
        let mut n = 0;
        for y in r.1..=r.3.min(self.h - 1) {
            for x in r.0..=r.2.min(self.w - 1) {
                let p = self.at(x, y).map(|v| v as i32);
                if (p[0] - 236).abs() <= 20 && p[1] <= 30 && (p[2] - 79).abs() <= 25 {
                    n += 1;
                }
            }
        }
        n
    }

    /// Data in a rectangle of a dark viewer: coloured pixels (channel spread above 60) that
    /// differ by more than 50 from their row's median colour (the background, which may be
    /// a gradient); grey grid lines and labels are not data.
    pub fn data_pixels(&self, r: (usize, usize, usize, usize)) -> usize {
        let mut n = 0;
        for y in r.1..r.3.min(self.h) {
            let row: Vec<[u8; 3]> = (r.0..r.2.min(self.w)).map(|x| self.at(x, y)).collect();
            let med: Vec<i32> = (0..3)
                .map(|i| {
                    let mut v: Vec<u8> = row.iter().map(|p| p[i]).collect();
                    v.sort_unstable();
                    v[v.len() / 2] as i32
                })
                .collect();
            for p in &row {
                let spread = *p.iter().max().unwrap() as i32 - *p.iter().min().unwrap() as i32;
                let diff = (0..3).map(|i| (p[i] as i32 - med[i]).abs()).max().unwrap();
                if spread > 60 && diff > 50 {
                    n += 1;
                }
            }
        }
        n
    }

    /// Lines of light text in a rectangle of a dark viewer: runs of rows with at least 8
    /// pixels brighter than 120.
    pub fn text_lines(&self, r: (usize, usize, usize, usize)) -> usize {
        let mut lines = 0;
        let mut inside = false;
        for y in r.1..r.3.min(self.h) {
            let bright = (r.0..r.2.min(self.w))
                .filter(|&x| self.at(x, y).iter().any(|v| *v > 120))
                .count();
            if bright >= 8 && !inside {
                lines += 1;
            }
            inside = bright >= 8;
        }
        lines
    }
}

/// A program: the environment variable's path if set, else the first name that runs.
pub fn program(var: &str, names: &[&str], probe: &str) -> Option<String> {
    if let Ok(p) = std::env::var(var) {
        return Some(p);
    }
    names
        .iter()
        .find(|n| {
            Command::new(n)
                .arg(probe)
                .output()
                .map(|o| o.status.success())
                .unwrap_or(false)
        })
        .map(|n| n.to_string())
}

/// Headless Chromium (POECAL_CHROMIUM or `chromium` / `chromium-browser` on PATH).
pub fn chromium() -> Option<String> {
    program("POECAL_CHROMIUM", &["chromium", "chromium-browser"], "--version")
}

/// Takes a screenshot of `html` (a local file) at `w`×`h` CSS pixels into `png`.
pub fn browser_shot(chrome: &str, html: &Path, png: &Path, w: u32, h: u32) {
    let profile = std::env::temp_dir().join(format!(
        "poecal-chromium-{}-{}",
        std::process::id(),
        png.file_stem().unwrap().to_string_lossy()
    ));
    let out = Command::new(chrome)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--no-first-run",
            "--hide-scrollbars",
            "--force-color-profile=srgb",
            "--force-device-scale-factor=1",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .arg(format!("--screenshot={}", png.display()))
        .arg(format!("--window-size={w},{h}"))
        .arg(format!("file://{}", html.canonicalize().unwrap().display()))
        .output()
        .expect("run chromium");
    let _ = std::fs::remove_dir_all(&profile);
    assert!(
        png.exists(),
        "chromium wrote no screenshot: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Whether `xvfb-run` is on PATH (the viewer screenshot needs an X server).
pub fn xvfb() -> bool {
    Command::new("sh")
        .args(["-c", "command -v xvfb-run"])
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false)
}

/// Where a test keeps its screenshots for people to look at: POECAL_SCREENS if set.
pub fn keep(png: &Path) -> Option<PathBuf> {
    let dir = std::env::var("POECAL_SCREENS").ok()?;
    let to = Path::new(&dir).join(png.file_name()?);
    std::fs::create_dir_all(&dir).ok()?;
    std::fs::copy(png, &to).ok()?;
    Some(to)
}
