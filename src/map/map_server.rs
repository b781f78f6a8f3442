//! ROS map_server maps: a YAML file (image, resolution, origin, negate, occupied_thresh,
//! free_thresh, mode) and a PGM (P5 or P2) image. The result uses the internal codes; rows are
//! flipped so that the row index grows with world y (the PGM's first row is the top).

use super::grid::{codes, Grid, MapInfo};
use crate::error::{InputError, InputResult};
use std::path::Path;

/// The map_server YAML fields (other keys, which some tools add, are ignored).
#[derive(serde::Deserialize)]
struct MapYaml {
    image: Option<String>,
    resolution: Option<serde_yaml_ng::Value>,
    origin: Option<serde_yaml_ng::Value>,
    negate: Option<serde_yaml_ng::Value>,
    occupied_thresh: Option<serde_yaml_ng::Value>,
    free_thresh: Option<serde_yaml_ng::Value>,
    mode: Option<String>,
}

/// Loads a map_server YAML (and the image it names, relative to the YAML). The YAML is read
/// by a YAML parser, so quoted paths, flow or block lists and comments all work; the image
/// is a PGM (P5/P2) or a PNG (grey, grey+alpha, RGB or RGBA: the mean of the colour channels,
/// as map_server takes it).
pub fn load_map_server(yaml_path: &Path) -> InputResult<MapInfo> {
    let text =
        std::fs::read_to_string(yaml_path).map_err(|e| InputError::new(yaml_path, format!("cannot read: {e}")))?;
    let y: MapYaml = serde_yaml_ng::from_str(&text).map_err(|e| {
        let at = e.location().map(|l| format!("line {}: ", l.line())).unwrap_or_default();
        InputError::new(yaml_path, format!("{at}not a map_server YAML: {}", e.to_string().lines().next().unwrap_or("")))
    })?;
    let missing = |k: &str| InputError::new(yaml_path, format!("missing field `{k}`"));
    let num_of = |k: &str, v: &Option<serde_yaml_ng::Value>| -> InputResult<f64> {
        let v = v.as_ref().ok_or_else(|| missing(k))?;
        v.as_f64()
            .filter(|x| x.is_finite())
            .ok_or_else(|| InputError::new(yaml_path, format!("field `{k}`: `{}` is not a number", show(v))))
    };
    let image = y.image.clone().ok_or_else(|| missing("image"))?;
    let resolution = num_of("resolution", &y.resolution)?;
    if resolution <= 0.0 {
        return Err(InputError::new(yaml_path, "field `resolution`: must be positive"));
    }
    let origin_v = y.origin.as_ref().ok_or_else(|| missing("origin"))?;
    // A number, or a word a YAML 1.1 writer may leave for one (`nan`, `inf`), which the range
    // check below then refuses by name.
    let number =
        |v: &serde_yaml_ng::Value| v.as_f64().or_else(|| v.as_str().and_then(|t| t.trim().parse::<f64>().ok()));
    let origin: Vec<f64> = origin_v
        .as_sequence()
        .map(|s| s.iter().map(number).collect::<Option<Vec<f64>>>())
        .unwrap_or(None)
        .filter(|o| o.len() == 3)
        .ok_or_else(|| {
            InputError::new(yaml_path, format!("field `origin`: `{}` is not [x, y, yaw]", show(origin_v)))
        })?;
    if !origin.iter().all(|v| v.is_finite() && v.abs() <= 1e7) {
        return Err(InputError::new(
            yaml_path,
            format!("field `origin`: `{}` must be finite numbers within ±1e7 m", show(origin_v)),
        ));
    }
    let negate_v = y.negate.as_ref().ok_or_else(|| missing("negate"))?;
    let negate = match negate_v {
        serde_yaml_ng::Value::Bool(b) => *b as i64,
        v => v
            .as_i64()
            .filter(|n| *n == 0 || *n == 1)
            .ok_or_else(|| InputError::new(yaml_path, format!("field `negate`: expected 0 or 1, got `{}`", show(v))))?,
    };
    let occ = num_of("occupied_thresh", &y.occupied_thresh)?;
    let free = num_of("free_thresh", &y.free_thresh)?;
    if !(0.0..=1.0).contains(&occ) || !(0.0..=1.0).contains(&free) || free > occ {
        return Err(InputError::new(yaml_path, "fields `free_thresh`/`occupied_thresh`: need 0 ≤ free ≤ occupied ≤ 1"));
    }
    if let Some(mode) = &y.mode {
        if mode != "trinary" && mode != "scale" {
            return Err(InputError::new(
                yaml_path,
                format!("field `mode`: `{mode}` is not supported (trinary, scale)"),
            ));
        }
    }
    let img_path = yaml_path.parent().unwrap_or(Path::new(".")).join(&image);
    let is_png = img_path.extension().is_some_and(|e| e.eq_ignore_ascii_case("png"));
    let (w, h, px) = if is_png { read_png_grey(&img_path)? } else { read_pgm(&img_path)? };
    let mut grid = Grid::filled(w, h, codes::UNKNOWN);
    for r in 0..h {
        for c in 0..w {
            let v = px[r * w + c] as f64 / 255.0;
            let p = if negate != 0 { v } else { 1.0 - v };
            let code = if p > occ {
                codes::OCCUPIED
            } else if p < free {
                codes::FREE
            } else {
                codes::UNKNOWN
            };
            grid.set(c, h - 1 - r, code);
        }
    }
    Ok(MapInfo { grid, origin_x: origin[0], origin_y: origin[1], cell_size: resolution })
}

/// A YAML value for messages, lists in flow style (`[a, b, c]`).
fn show(v: &serde_yaml_ng::Value) -> String {
    match v {
        serde_yaml_ng::Value::Sequence(items) => format!("[{}]", items.iter().map(show).collect::<Vec<_>>().join(", ")),
        _ => serde_yaml_ng::to_string(v).map(|s| s.trim().replace('\n', " ")).unwrap_or_default(),
    }
}

/// Reads an 8-bit PNG as one grey value per pixel (the mean of the colour channels; alpha
/// ignored), top row first.
fn read_png_grey(path: &Path) -> InputResult<(usize, usize, Vec<u8>)> {
    let bad = |m: String| InputError::new(path, m);
    let f = std::fs::File::open(path).map_err(|e| bad(format!("cannot read map image: {e}")))?;
    let mut dec = png::Decoder::new(std::io::BufReader::new(f));
    dec.set_transformations(png::Transformations::EXPAND | png::Transformations::STRIP_16);
    let mut reader = dec.read_info().map_err(|e| bad(format!("not a readable PNG: {e}")))?;
    let (w, h) = (reader.info().width as usize, reader.info().height as usize);
    if w.checked_mul(h).is_none_or(|c| c > crate::map::MAX_GRID_CELLS || c == 0) {
        return Err(bad(format!("PNG header: {w} × {h} pixels is outside 1..={} cells", crate::map::MAX_GRID_CELLS)));
    }
    let size = reader.output_buffer_size().ok_or_else(|| bad("PNG too large".into()))?;
    let mut buf = vec![0u8; size];
    let frame = reader.next_frame(&mut buf).map_err(|e| bad(format!("corrupt PNG data: {e}")))?;
    let (ct, _) = reader.output_color_type();
    let ch = ct.samples();
    let colour = match ct {
        png::ColorType::Grayscale | png::ColorType::GrayscaleAlpha => 1,
        _ => 3,
    };
    let line = frame.line_size;
    let mut out = Vec::with_capacity(w * h);
    for r in 0..h {
        for c in 0..w {
            let px = &buf[r * line + c * ch..r * line + c * ch + colour];
            out.push((px.iter().map(|&v| v as u32).sum::<u32>() / colour as u32) as u8);
        }
    }
    Ok((w, h, out))
}

/// Reads a binary (P5) or ASCII (P2) PGM with maxval ≤ 255.
fn read_pgm(path: &Path) -> InputResult<(usize, usize, Vec<u8>)> {
    let bytes = std::fs::read(path).map_err(|e| InputError::new(path, format!("cannot read map image: {e}")))?;
    let mut pos = 0usize;
    let mut token = |bytes: &[u8]| -> Option<String> {
        loop {
            while pos < bytes.len() && bytes[pos].is_ascii_whitespace() {
                pos += 1;
            }
            if pos < bytes.len() && bytes[pos] == b'#' {
                while pos < bytes.len() && bytes[pos] != b'\n' {
                    pos += 1;
                }
                continue;
            }
            break;
        }
        let start = pos;
        while pos < bytes.len() && !bytes[pos].is_ascii_whitespace() {
            pos += 1;
        }
        (pos > start).then(|| String::from_utf8_lossy(&bytes[start..pos]).into_owned())
    };
    let bad = |m: &str| InputError::new(path, m.to_string());
    let magic = token(&bytes).ok_or_else(|| bad("empty file, expected a PGM"))?;
    if magic != "P5" && magic != "P2" {
        return Err(bad("not a PGM (expected magic P5 or P2)"));
    }
    let mut num = |name: &str| -> InputResult<usize> {
        token(&bytes).and_then(|t| t.parse().ok()).ok_or_else(|| bad(&format!("PGM header: bad {name}")))
    };
    let w = num("width")?;
    let h = num("height")?;
    let maxval = num("maxval")?;
    if w == 0 || h == 0 || maxval == 0 || maxval > 255 {
        return Err(bad("PGM header: need width, height > 0 and 0 < maxval ≤ 255"));
    }
    let cells = w.checked_mul(h).filter(|&c| c <= crate::map::MAX_GRID_CELLS);
    if cells.is_none() {
        return Err(bad(&format!(
            "PGM header: {w} × {h} pixels is above the limit of {} cells",
            crate::map::MAX_GRID_CELLS
        )));
    }
    let scale = |v: usize| ((v * 255) / maxval).min(255) as u8;
    let data = if magic == "P5" {
        let start = pos + 1;
        if bytes.len() < start + w * h {
            return Err(bad(&format!("PGM data truncated: {} of {} pixels", bytes.len().saturating_sub(start), w * h)));
        }
        bytes[start..start + w * h].iter().map(|&v| scale(v as usize)).collect()
    } else {
        let mut v = Vec::with_capacity(w * h);
        for i in 0..w * h {
            let p = num("pixel")?;
            if p > maxval {
                return Err(bad(&format!(
                    "PGM pixel {i} (row {}, column {}): value {p} is above maxval {maxval}",
                    i / w,
                    i % w
                )));
            }
            v.push(scale(p));
        }
        v
    };
    Ok((w, h, data))
}
