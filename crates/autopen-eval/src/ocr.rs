//! Reading images with an outside OCR engine (Tesseract, `tesseract` on the PATH with its
//! English data), for the benchmarks that ask whether what autopen writes can be read.
//! Not used by `cargo test`: the engine is not a build dependency.

use autopen::error::{Error, Result};
use std::path::Path;
use std::process::Command;
use std::sync::Mutex;

/// Tesseract's page segmentation mode for one line of text.
pub const PSM_LINE: u32 = 7;

/// Read every PNG of `pngs` with Tesseract in page segmentation mode `psm`, on `threads`
/// processes at a time (each limited to one thread: the machine is shared); the readings,
/// trimmed, in the order of the images. Fails on the first image that cannot be read,
/// saying why (and how to install the engine when it is missing).
pub fn read_pngs(pngs: &[Vec<u8>], psm: u32, threads: usize) -> Result<Vec<String>> {
    read_pngs_in(pngs, psm, threads, "eng")
}

/// [`read_pngs`] with Tesseract's data for `languages` (`eng+deu+fra+spa`: the names and
/// addresses of the legibility benchmark, whose letters English data does not know).
pub fn read_pngs_in(
    pngs: &[Vec<u8>],
    psm: u32,
    threads: usize,
    languages: &str,
) -> Result<Vec<String>> {
    let dir = std::env::temp_dir().join(format!("autopen-ocr-{}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
    let next = Mutex::new(0usize);
    let out = Mutex::new(vec![String::new(); pngs.len()]);
    let failure = Mutex::new(None::<Error>);
    std::thread::scope(|s| {
        for _ in 0..threads.max(1) {
            s.spawn(|| {
                while let Some(i) = take(&next, pngs.len()) {
                    if failure.lock().map_or(true, |f| f.is_some()) {
                        break;
                    }
                    match read_one(&dir, i, &pngs[i], psm, languages) {
                        Ok(text) => {
                            if let Ok(mut o) = out.lock() {
                                o[i] = text;
                            }
                        }
                        Err(e) => {
                            if let Ok(mut f) = failure.lock() {
                                *f = Some(e);
                            }
                        }
                    }
                }
            });
        }
    });
    let _ = std::fs::remove_dir_all(&dir);
    if let Some(e) = failure.into_inner().unwrap_or_else(|e| e.into_inner()) {
        return Err(e);
    }
    Ok(out.into_inner().unwrap_or_else(|e| e.into_inner()))
}

/// The next image number to read, `None` when all are taken.
fn take(next: &Mutex<usize>, n: usize) -> Option<usize> {
    let mut k = next.lock().unwrap_or_else(|e| e.into_inner());
    let i = *k;
    *k += 1;
    (i < n).then_some(i)
}

/// Write image `i` into `dir` and read it.
fn read_one(dir: &Path, i: usize, png: &[u8], psm: u32, languages: &str) -> Result<String> {
    let file = dir.join(format!("{i}.png"));
    std::fs::write(&file, png).map_err(|e| Error::io(&file, e))?;
    let out = Command::new("tesseract")
        .arg(&file)
        .arg("stdout")
        .args(["--psm", &psm.to_string(), "-l", languages])
        .env("OMP_THREAD_LIMIT", "1")
        .output()
        .map_err(|e| {
            Error::Invalid(format!(
                "tesseract could not be run ({e}); install it with `apt-get install tesseract-ocr tesseract-ocr-eng` (and tesseract-ocr-deu, -fra, -spa for the names)"
            ))
        })?;
    if !out.status.success() {
        return Err(Error::Invalid(format!(
            "tesseract failed on {}: {}",
            file.display(),
            String::from_utf8_lossy(&out.stderr).trim()
        )));
    }
    Ok(String::from_utf8_lossy(&out.stdout).trim().to_string())
}
