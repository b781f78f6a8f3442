//! Gazebo SDFormat worlds → the solids a 2D simulator needs.
//!
//! What is read (SDF 1.4–1.11, as real worlds use it):
//! - `<world>` children `<model>` and `<include>`; a file holding a bare `<model>` is a world
//!   of one model;
//! - `<include>` with `<uri>` (`model://NAME`, `file://…`, or a path relative to the including
//!   file) and its `<name>`, `<pose>` and `<static>` overrides; `model://NAME` is looked up in
//!   every directory of the model path (`NAME/model.sdf`, or the file `model.config` names);
//! - nested `<model>`s; `<link>` and `<collision>` `<pose>`s composed with the model's, all as
//!   nalgebra `Isometry3` (x y z roll pitch yaw, `degrees`, or `rotation_format="quat_xyzw"`);
//!   a pose `relative_to` (or SDF 1.6 `frame`) must name the parent frame, or be empty;
//! - collision geometry `box`, `cylinder`, `sphere`, `capsule`, `polyline`, `mesh` (COLLADA,
//!   STL, OBJ through mesh-loader: the COLLADA `<unit>` applies, a `Y_UP` file is turned to Z
//!   up, and `<scale>` multiplies on top), `plane` and `empty` (ignored: floors).
//!
//! Every collision becomes a [`Solid`]: triangles in the world frame. Primitives are
//! tessellated (cylinders and spheres with 32 segments, which is within 0.5 % of the radius).
//! Non-static models are imported as fixed obstacles, with a warning. A missing file is an
//! error naming the URI and every directory searched.
//!
//! [`footprint_grid`] turns the solids into an occupancy grid: the part of every solid inside
//! a height band, so floor paint and a roof vanish and a hollow enclosure stays hollow.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

use crate::error::{InputError, InputResult};
use crate::map::{codes, Grid, MapInfo};

/// Deepest `<include>`/`<model>` nesting accepted (a cycle of includes ends here).
pub use crate::limits::MAX_SDF_NESTING as MAX_NESTING;
/// Most triangles one world may hold after tessellation and mesh loading.
pub use crate::limits::MAX_TRIANGLES;
/// Segments of a tessellated circle.
const SEGMENTS: usize = 32;

/// One collision geometry in the world frame.
#[derive(Clone, Debug)]
pub struct Solid {
    /// `model::nested::link::collision`, for messages and summaries.
    pub name: String,
    /// The top-level model it belongs to.
    pub model: String,
    pub triangles: Vec<[Point3<f64>; 3]>,
}

impl Solid {
    /// Lowest and highest z of the solid (m).
    pub fn z_range(&self) -> (f64, f64) {
        let mut lo = f64::INFINITY;
        let mut hi = f64::NEG_INFINITY;
        for t in &self.triangles {
            for p in t {
                lo = lo.min(p.z);
                hi = hi.max(p.z);
            }
        }
        (lo, hi)
    }
}

/// An imported world: its solids and what the importer wants the user to know.
#[derive(Clone, Debug, Default)]
pub struct SdfScene {
    pub solids: Vec<Solid>,
    pub warnings: Vec<String>,
}

/// Where `model://` URIs are looked up: the given directories, then `GZ_SIM_RESOURCE_PATH`
/// and `GAZEBO_MODEL_PATH` (colon-separated), in that order.
pub fn model_search_path(given: &[PathBuf]) -> Vec<PathBuf> {
    let mut out: Vec<PathBuf> = given.to_vec();
    for var in ["GZ_SIM_RESOURCE_PATH", "GAZEBO_MODEL_PATH"] {
        if let Ok(v) = std::env::var(var) {
            out.extend(v.split(':').filter(|s| !s.is_empty()).map(PathBuf::from));
        }
    }
    out
}

struct Ctx<'a> {
    search: &'a [PathBuf],
    scene: SdfScene,
    meshes: HashMap<PathBuf, std::rc::Rc<Vec<[Point3<f64>; 3]>>>,
    triangles: usize,
}

/// Reads an SDF world (or model) file and everything it includes.
pub fn load_sdf_world(path: &Path, search: &[PathBuf]) -> InputResult<SdfScene> {
    let mut ctx = Ctx { search, scene: SdfScene::default(), meshes: HashMap::new(), triangles: 0 };
    let text = read(path)?;
    let doc = parse_xml(path, &text)?;
    let root = doc.root_element();
    if !root.has_tag_name("sdf") {
        return Err(InputError::new(path, format!("expected an <sdf> root element, got <{}>", root.tag_name().name())));
    }
    let mut any = false;
    for top in root.children().filter(|n| n.is_element()) {
        match top.tag_name().name() {
            "world" => {
                any = true;
                for n in top.children().filter(|n| n.is_element()) {
                    match n.tag_name().name() {
                        "model" => model(&mut ctx, path, n, &Isometry3::identity(), None, None, "world", false, 0)?,
                        "include" => include(&mut ctx, path, n, &Isometry3::identity(), "world", false, 0)?,
                        _ => {}
                    }
                }
            }
            "model" => {
                any = true;
                model(&mut ctx, path, top, &Isometry3::identity(), None, None, "world", false, 0)?;
            }
            _ => {}
        }
    }
    if !any {
        return Err(InputError::new(path, "<sdf> holds neither a <world> nor a <model>"));
    }
    Ok(ctx.scene)
}

fn read(path: &Path) -> InputResult<String> {
    let meta = std::fs::metadata(path).map_err(|e| InputError::new(path, format!("cannot read: {e}")))?;
    if meta.len() > 256 << 20 {
        return Err(InputError::new(path, format!("{} bytes is above the 256 MiB limit for an SDF file", meta.len())));
    }
    std::fs::read_to_string(path).map_err(|e| InputError::new(path, format!("cannot read: {e}")))
}

fn parse_xml<'a>(path: &Path, text: &'a str) -> InputResult<roxmltree::Document<'a>> {
    let opt = roxmltree::ParsingOptions { allow_dtd: true, ..Default::default() };
    roxmltree::Document::parse_with_options(text, opt).map_err(|e| InputError::new(path, format!("not valid XML: {e}")))
}

fn child<'a, 'i>(n: roxmltree::Node<'a, 'i>, tag: &str) -> Option<roxmltree::Node<'a, 'i>> {
    n.children().find(|c| c.has_tag_name(tag))
}

fn text_of(n: roxmltree::Node) -> String {
    n.text().unwrap_or("").trim().to_string()
}

fn line_of(doc_node: roxmltree::Node) -> u32 {
    doc_node.document().text_pos_at(doc_node.range().start).row
}

fn err_at(path: &Path, n: roxmltree::Node, msg: impl std::fmt::Display) -> InputError {
    InputError::new(path, format!("line {} <{}>: {msg}", line_of(n), n.tag_name().name()))
}

fn numbers(path: &Path, n: roxmltree::Node, want: &[usize]) -> InputResult<Vec<f64>> {
    let t = text_of(n);
    let v: Option<Vec<f64>> = t.split_whitespace().map(|s| s.parse::<f64>().ok()).collect();
    match v {
        Some(v) if want.contains(&v.len()) && v.iter().all(|x| x.is_finite()) => Ok(v),
        _ => Err(err_at(path, n, format!("expected {want:?} finite numbers, got \"{t}\""))),
    }
}

fn positive(path: &Path, n: roxmltree::Node, tag: &str) -> InputResult<f64> {
    let c = child(n, tag).ok_or_else(|| err_at(path, n, format!("needs <{tag}>")))?;
    let v = numbers(path, c, &[1])?[0];
    if v > 0.0 && v < 1e6 {
        Ok(v)
    } else {
        Err(err_at(path, c, format!("must be positive and below 1e6 m, got {v}")))
    }
}

/// A `<pose>` child as an isometry (identity when absent). `parent` names the frame the pose
/// may say it is relative to.
fn pose(path: &Path, n: roxmltree::Node, parents: &[&str]) -> InputResult<Option<Isometry3<f64>>> {
    let Some(p) = child(n, "pose") else { return Ok(None) };
    for attr in ["relative_to", "frame"] {
        if let Some(f) = p.attribute(attr) {
            if !f.is_empty() && !parents.contains(&f) {
                return Err(err_at(
                    path,
                    p,
                    format!(
                        "{attr}=\"{f}\" is not supported: only the parent frame ({}) may be named",
                        parents.join(" or ")
                    ),
                ));
            }
        }
    }
    let quat = p.attribute("rotation_format") == Some("quat_xyzw");
    let v = numbers(path, p, if quat { &[7] } else { &[6] })?;
    if v.iter().any(|x| x.abs() > 1e7) {
        return Err(err_at(path, p, "values beyond ±1e7 are not a pose"));
    }
    let t = Translation3::new(v[0], v[1], v[2]);
    let r = if quat {
        let q = nalgebra::Quaternion::new(v[6], v[3], v[4], v[5]);
        if q.norm() < 1e-9 {
            return Err(err_at(path, p, "the quaternion is zero"));
        }
        UnitQuaternion::from_quaternion(q)
    } else {
        let k = if p.attribute("degrees") == Some("true") { std::f64::consts::PI / 180.0 } else { 1.0 };
        UnitQuaternion::from_euler_angles(v[3] * k, v[4] * k, v[5] * k)
    };
    Ok(Some(Isometry3::from_parts(t, r)))
}

fn is_static(path: &Path, n: roxmltree::Node) -> InputResult<Option<bool>> {
    let Some(s) = child(n, "static") else { return Ok(None) };
    match text_of(s).as_str() {
        "1" | "true" => Ok(Some(true)),
        "0" | "false" => Ok(Some(false)),
        t => Err(err_at(path, s, format!("expected true/false/1/0, got \"{t}\""))),
    }
}

/// A `<model>`: its links' collisions, nested models and includes. `name` and `pose_override`
/// come from an enclosing `<include>`.
#[allow(clippy::too_many_arguments)]
fn model(
    ctx: &mut Ctx,
    path: &Path,
    n: roxmltree::Node,
    parent: &Isometry3<f64>,
    name_override: Option<&str>,
    overrides: Option<(Option<Isometry3<f64>>, Option<bool>)>,
    parent_frame: &str,
    parent_static: bool,
    depth: usize,
) -> InputResult<()> {
    if depth > MAX_NESTING {
        return Err(err_at(path, n, format!("models nest deeper than {MAX_NESTING} levels (an include cycle?)")));
    }
    let own = n.attribute("name").unwrap_or("");
    let name = name_override.unwrap_or(own).to_string();
    let (pose_o, static_o) = overrides.unwrap_or((None, None));
    let local = match pose_o {
        Some(p) => p,
        None => pose(path, n, &[parent_frame, "world"])?.unwrap_or_else(Isometry3::identity),
    };
    let frame = parent * local;
    // A model nested in (or included by) a static model is static too.
    let st = parent_static || static_o.or(is_static(path, n)?).unwrap_or(false);
    let mut has_collision = false;
    for c in n.children().filter(|c| c.is_element()) {
        match c.tag_name().name() {
            "link" => {
                let link_name = c.attribute("name").unwrap_or("");
                let lp = pose(path, c, &[own, &name, "__model__"])?.unwrap_or_else(Isometry3::identity);
                let lf = frame * lp;
                for col in c.children().filter(|x| x.has_tag_name("collision")) {
                    let cp = pose(path, col, &[link_name])?.unwrap_or_else(Isometry3::identity);
                    let cf = lf * cp;
                    let geom = child(col, "geometry").ok_or_else(|| err_at(path, col, "needs <geometry>"))?;
                    let tris = geometry(ctx, path, geom, &cf)?;
                    if let Some(tris) = tris {
                        has_collision = true;
                        ctx.triangles += tris.len();
                        if ctx.triangles > MAX_TRIANGLES {
                            return Err(err_at(
                                path,
                                col,
                                format!("the world holds more than {MAX_TRIANGLES} collision triangles"),
                            ));
                        }
                        ctx.scene.solids.push(Solid {
                            name: format!("{name}::{link_name}::{}", col.attribute("name").unwrap_or("")),
                            model: name.clone(),
                            triangles: tris,
                        });
                    }
                }
            }
            "model" => model(ctx, path, c, &frame, None, None, own, st, depth + 1)?,
            "include" => include(ctx, path, c, &frame, own, st, depth + 1)?,
            _ => {}
        }
    }
    if has_collision && !st {
        ctx.scene.warnings.push(format!(
            "{}: model \"{name}\" is not static; it is imported as a fixed obstacle where it stands",
            path.display()
        ));
    }
    Ok(())
}

fn include(
    ctx: &mut Ctx,
    path: &Path,
    n: roxmltree::Node,
    parent: &Isometry3<f64>,
    parent_frame: &str,
    parent_static: bool,
    depth: usize,
) -> InputResult<()> {
    if depth > MAX_NESTING {
        return Err(err_at(path, n, format!("includes nest deeper than {MAX_NESTING} levels (an include cycle?)")));
    }
    let uri_n = child(n, "uri").ok_or_else(|| err_at(path, n, "needs <uri>"))?;
    let uri = text_of(uri_n);
    let file = resolve_model(ctx.search, path, &uri).map_err(|m| err_at(path, uri_n, m))?;
    let text = read(&file)?;
    let doc = parse_xml(&file, &text)?;
    let root = doc.root_element();
    let m = if root.has_tag_name("model") {
        root
    } else {
        root.children()
            .find(|c| c.has_tag_name("model"))
            .ok_or_else(|| InputError::new(&file, format!("included from {}: holds no <model>", path.display())))?
    };
    let name = child(n, "name").map(text_of);
    let p = pose(path, n, &[parent_frame, "world"])?;
    let st = is_static(path, n)?;
    model(ctx, &file, m, parent, name.as_deref(), Some((p, st)), parent_frame, parent_static, depth + 1)
}

/// The model file a `<uri>` names: `model://NAME` in the search path (its `model.config`'s
/// `<sdf>`, else `model.sdf`), `file://PATH`, or a path relative to the including file.
fn resolve_model(search: &[PathBuf], from: &Path, uri: &str) -> Result<PathBuf, String> {
    let dir_file = |d: &Path| -> Option<PathBuf> {
        if d.is_file() {
            return Some(d.to_path_buf());
        }
        let cfg = d.join("model.config");
        if let Ok(t) = std::fs::read_to_string(&cfg) {
            if let Ok(doc) = roxmltree::Document::parse(&t) {
                if let Some(s) = doc.descendants().find(|x| x.has_tag_name("sdf")) {
                    let f = d.join(s.text().unwrap_or("").trim());
                    if f.is_file() {
                        return Some(f);
                    }
                }
            }
        }
        let f = d.join("model.sdf");
        f.is_file().then_some(f)
    };
    if let Some(rest) = uri.strip_prefix("model://") {
        for d in search {
            if let Some(f) = dir_file(&d.join(rest)) {
                return Ok(f);
            }
        }
        return Err(not_found(uri, search));
    }
    let p = match uri.strip_prefix("file://") {
        Some(rest) => PathBuf::from(rest),
        None => from.parent().unwrap_or(Path::new(".")).join(uri),
    };
    dir_file(&p).ok_or_else(|| format!("model \"{uri}\" not found (looked at {})", p.display()))
}

fn not_found(uri: &str, search: &[PathBuf]) -> String {
    if search.is_empty() {
        format!("\"{uri}\" not found: no model path is set (world `gazebo.model_path`, GZ_SIM_RESOURCE_PATH or GAZEBO_MODEL_PATH)")
    } else {
        let dirs: Vec<String> = search.iter().map(|d| d.display().to_string()).collect();
        format!("\"{uri}\" not found in any directory searched: {}", dirs.join(", "))
    }
}

/// A mesh file named by a `<mesh><uri>`.
fn resolve_mesh(search: &[PathBuf], from: &Path, uri: &str) -> Result<PathBuf, String> {
    if let Some(rest) = uri.strip_prefix("model://") {
        for d in search {
            let f = d.join(rest);
            if f.is_file() {
                return Ok(f);
            }
        }
        // A model's own meshes also resolve next to its model file's folder.
        if let Some(model_dir) = from.parent().and_then(|p| p.parent()) {
            let f = model_dir.join(rest);
            if f.is_file() {
                return Ok(f);
            }
        }
        return Err(not_found(uri, search));
    }
    if uri.starts_with("package://") || uri.contains("://") && !uri.starts_with("file://") {
        return Err(format!("mesh URI \"{uri}\": only model://, file:// and relative paths are resolved"));
    }
    let p = match uri.strip_prefix("file://") {
        Some(rest) => PathBuf::from(rest),
        None => from.parent().unwrap_or(Path::new(".")).join(uri),
    };
    if p.is_file() {
        Ok(p)
    } else {
        Err(format!("mesh \"{uri}\" not found (looked at {})", p.display()))
    }
}

/// The triangles of one `<geometry>` in the world frame; `None` for geometry that is not an
/// obstacle (plane, empty).
fn geometry(
    ctx: &mut Ctx,
    path: &Path,
    g: roxmltree::Node,
    frame: &Isometry3<f64>,
) -> InputResult<Option<Vec<[Point3<f64>; 3]>>> {
    let Some(shape) = g.children().find(|c| c.is_element()) else {
        return Err(err_at(path, g, "is empty"));
    };
    let local: Vec<[Point3<f64>; 3]> = match shape.tag_name().name() {
        "plane" | "empty" => return Ok(None),
        "box" => {
            let s = child(shape, "size").ok_or_else(|| err_at(path, shape, "needs <size>"))?;
            let v = numbers(path, s, &[3])?;
            if v.iter().any(|x| !(*x > 0.0 && *x < 1e6)) {
                return Err(err_at(path, s, "box sizes must be positive and below 1e6 m"));
            }
            cuboid(v[0] / 2.0, v[1] / 2.0, v[2] / 2.0)
        }
        "cylinder" => {
            let r = positive(path, shape, "radius")?;
            let l = positive(path, shape, "length")?;
            prism(&circle(r), -l / 2.0, l / 2.0)
        }
        "capsule" => {
            let r = positive(path, shape, "radius")?;
            let l = positive(path, shape, "length")?;
            let mut t = prism(&circle(r), -l / 2.0, l / 2.0);
            t.extend(sphere(r).into_iter().map(|tri| tri.map(|p| p + Vector3::new(0.0, 0.0, p.z.signum() * l / 2.0))));
            t
        }
        "sphere" => sphere(positive(path, shape, "radius")?),
        "polyline" => {
            let h = positive(path, shape, "height")?;
            let mut pts = Vec::new();
            for p in shape.children().filter(|c| c.has_tag_name("point")) {
                let v = numbers(path, p, &[2])?;
                pts.push([v[0], v[1]]);
            }
            if pts.len() < 3 {
                return Err(err_at(path, shape, "needs at least 3 <point>s"));
            }
            prism(&pts, 0.0, h)
        }
        "mesh" => {
            let u = child(shape, "uri").ok_or_else(|| err_at(path, shape, "needs <uri>"))?;
            let uri = text_of(u);
            if child(shape, "submesh").is_some() {
                return Err(err_at(path, shape, "<submesh> is not supported (the whole mesh would be used)"));
            }
            let scale = match child(shape, "scale") {
                Some(s) => {
                    let v = numbers(path, s, &[3])?;
                    if v.iter().any(|x| *x == 0.0 || x.abs() > 1e6) {
                        return Err(err_at(path, s, "scale factors must be non-zero and below 1e6"));
                    }
                    Vector3::new(v[0], v[1], v[2])
                }
                None => Vector3::new(1.0, 1.0, 1.0),
            };
            let file = resolve_mesh(ctx.search, path, &uri).map_err(|m| err_at(path, u, m))?;
            let tris = load_mesh(ctx, &file)?;
            tris.iter().map(|t| t.map(|p| Point3::from(p.coords.component_mul(&scale)))).collect()
        }
        other => {
            return Err(err_at(
                path,
                shape,
                format!("geometry <{other}> is not supported (box, cylinder, sphere, capsule, polyline, mesh, plane)"),
            ))
        }
    };
    Ok(Some(local.into_iter().map(|t| t.map(|p| frame * p)).collect()))
}

/// A mesh file's triangles in metres, Z up (cached per file).
fn load_mesh(ctx: &mut Ctx, file: &Path) -> InputResult<std::rc::Rc<Vec<[Point3<f64>; 3]>>> {
    if let Some(m) = ctx.meshes.get(file) {
        return Ok(m.clone());
    }
    let meta = std::fs::metadata(file).map_err(|e| InputError::new(file, format!("cannot read mesh: {e}")))?;
    if meta.len() > 512 << 20 {
        return Err(InputError::new(file, "mesh file above the 512 MiB limit"));
    }
    let ext = file.extension().map(|e| e.to_string_lossy().to_ascii_lowercase()).unwrap_or_default();
    let loader = mesh_loader::Loader::default();
    let unreadable = |e: std::io::Error| InputError::new(file, format!("unreadable mesh: {e}"));
    // COLLADA: the `<unit>` scales the whole scene, node transforms included. mesh-loader
    // scales the vertices but not the node translations, so the unit is taken out of the
    // file here and applied to the loaded result; the up axis likewise.
    let (scene, unit, y_up) = match ext.as_str() {
        "dae" => {
            let text =
                std::fs::read_to_string(file).map_err(|e| InputError::new(file, format!("cannot read mesh: {e}")))?;
            let doc = parse_xml(file, &text)?;
            let asset = doc.root_element().children().find(|c| c.has_tag_name("asset"));
            let unit_node = asset.and_then(|a| child(a, "unit"));
            let unit = match unit_node.and_then(|u| u.attribute("meter")) {
                Some(m) => m.trim().parse::<f64>().ok().filter(|u| u.is_finite() && *u > 0.0).ok_or_else(|| {
                    InputError::new(file, format!("<asset><unit meter=\"{m}\">: not a positive number"))
                })?,
                None => 1.0,
            };
            let up = asset.and_then(|a| child(a, "up_axis")).map(text_of).unwrap_or_else(|| "Y_UP".into());
            let y_up = match up.as_str() {
                "Z_UP" => false,
                "Y_UP" => true,
                other => {
                    return Err(InputError::new(
                        file,
                        format!("<up_axis>{other}</up_axis> is not supported (Y_UP, Z_UP)"),
                    ))
                }
            };
            let bytes = match unit_node {
                Some(u) => {
                    let r = u.range();
                    format!("{}<unit meter=\"1\" name=\"meter\"/>{}", &text[..r.start], &text[r.end..])
                }
                None => text.clone(),
            };
            (loader.load_collada_from_slice(bytes.as_bytes(), file).map_err(unreadable)?, unit, y_up)
        }
        // STL and OBJ carry no unit: metres, Z up (as Gazebo reads them).
        "stl" => (loader.load_stl(file).map_err(unreadable)?, 1.0, false),
        "obj" => (loader.load_obj(file).map_err(unreadable)?, 1.0, false),
        _ => return Err(InputError::new(file, "mesh format not supported (COLLADA .dae, STL, OBJ)")),
    };
    let mut out = Vec::new();
    for m in &scene.meshes {
        for f in &m.faces {
            let mut tri = [Point3::origin(); 3];
            for (k, &vi) in f.iter().enumerate() {
                let v = m.vertices.get(vi as usize).ok_or_else(|| {
                    InputError::new(file, format!("mesh \"{}\": face index {vi} out of range", m.name))
                })?;
                let (x, y, z) = (v[0] as f64 * unit, v[1] as f64 * unit, v[2] as f64 * unit);
                if !(x.is_finite() && y.is_finite() && z.is_finite()) {
                    return Err(InputError::new(file, format!("mesh \"{}\": a vertex is not finite", m.name)));
                }
                tri[k] = if y_up { Point3::new(x, -z, y) } else { Point3::new(x, y, z) };
            }
            out.push(tri);
        }
    }
    let rc = std::rc::Rc::new(out);
    ctx.meshes.insert(file.to_path_buf(), rc.clone());
    Ok(rc)
}

fn quad(a: Point3<f64>, b: Point3<f64>, c: Point3<f64>, d: Point3<f64>) -> [[Point3<f64>; 3]; 2] {
    [[a, b, c], [a, c, d]]
}

fn cuboid(hx: f64, hy: f64, hz: f64) -> Vec<[Point3<f64>; 3]> {
    let pts = [[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]];
    prism(&pts, -hz, hz)
}

fn circle(r: f64) -> Vec<[f64; 2]> {
    (0..SEGMENTS)
        .map(|k| {
            let a = 2.0 * std::f64::consts::PI * k as f64 / SEGMENTS as f64;
            [r * a.cos(), r * a.sin()]
        })
        .collect()
}

/// A closed prism over a polygon (side quads plus fan caps; the caps are exact for convex
/// outlines, and the footprint fill does not depend on them).
fn prism(pts: &[[f64; 2]], z0: f64, z1: f64) -> Vec<[Point3<f64>; 3]> {
    let mut t = Vec::new();
    let n = pts.len();
    for i in 0..n {
        let (p, q) = (pts[i], pts[(i + 1) % n]);
        t.extend(quad(
            Point3::new(p[0], p[1], z0),
            Point3::new(q[0], q[1], z0),
            Point3::new(q[0], q[1], z1),
            Point3::new(p[0], p[1], z1),
        ));
    }
    for z in [z0, z1] {
        for i in 1..n - 1 {
            t.push([
                Point3::new(pts[0][0], pts[0][1], z),
                Point3::new(pts[i][0], pts[i][1], z),
                Point3::new(pts[i + 1][0], pts[i + 1][1], z),
            ]);
        }
    }
    t
}

fn sphere(r: f64) -> Vec<[Point3<f64>; 3]> {
    let rings = SEGMENTS / 2;
    let at = |i: usize, j: usize| {
        let th = std::f64::consts::PI * i as f64 / rings as f64;
        let ph = 2.0 * std::f64::consts::PI * j as f64 / SEGMENTS as f64;
        Point3::new(r * th.sin() * ph.cos(), r * th.sin() * ph.sin(), r * th.cos())
    };
    let mut t = Vec::new();
    for i in 0..rings {
        for j in 0..SEGMENTS {
            t.extend(quad(at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)));
        }
    }
    t
}

/// The part of a triangle inside `z0 ≤ z ≤ z1`, as a convex polygon projected on the floor.
fn clip_to_band(t: &[Point3<f64>; 3], z0: f64, z1: f64) -> Vec<[f64; 2]> {
    let mut poly: Vec<Point3<f64>> = t.to_vec();
    for (z, keep_above) in [(z0, true), (z1, false)] {
        let inside = |p: &Point3<f64>| if keep_above { p.z >= z } else { p.z <= z };
        let mut out = Vec::with_capacity(poly.len() + 2);
        for i in 0..poly.len() {
            let a = poly[i];
            let b = poly[(i + 1) % poly.len()];
            if inside(&a) {
                out.push(a);
            }
            if inside(&a) != inside(&b) {
                let s = (z - a.z) / (b.z - a.z);
                out.push(a + (b - a) * s);
            }
        }
        poly = out;
        if poly.is_empty() {
            break;
        }
    }
    poly.iter().map(|p| [p.x, p.y]).collect()
}

/// Whether a convex polygon (possibly degenerate: a segment or a point) meets the square
/// `[x0, x0+s] × [y0, y0+s]` (separating axes: the square's and the polygon's edge normals).
fn polygon_meets_square(poly: &[[f64; 2]], x0: f64, y0: f64, s: f64) -> bool {
    let sq = [[x0, y0], [x0 + s, y0], [x0 + s, y0 + s], [x0, y0 + s]];
    let separated = |ax: [f64; 2]| {
        let proj = |pts: &[[f64; 2]]| {
            pts.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                let d = p[0] * ax[0] + p[1] * ax[1];
                (lo.min(d), hi.max(d))
            })
        };
        let (a0, a1) = proj(poly);
        let (b0, b1) = proj(&sq);
        a1 < b0 || b1 < a0
    };
    if separated([1.0, 0.0]) || separated([0.0, 1.0]) {
        return false;
    }
    let n = poly.len();
    for i in 0..n {
        let (p, q) = (poly[i], poly[(i + 1) % n]);
        let e = [q[0] - p[0], q[1] - p[1]];
        if e[0].abs() + e[1].abs() > 1e-12 && separated([-e[1], e[0]]) {
            return false;
        }
    }
    true
}

/// Which part of the solids a 2D robot meets.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FootprintSpec {
    /// Heights (m) between which geometry is an obstacle.
    pub band: [f64; 2],
    /// Cell size of the grid (m).
    pub resolution: f64,
}

/// Default height band: from 5 cm above the floor (above floor paint and markings) to 2 m
/// (above any mobile base and its 2D LiDAR, below hanging lamps and roofs).
pub const DEFAULT_BAND: [f64; 2] = [0.05, 2.0];

/// The floor extent (m) every solid's in-band part covers: (min_x, min_y, max_x, max_y).
pub fn footprint_extent(scenes: &[&SdfScene], band: [f64; 2]) -> Option<(f64, f64, f64, f64)> {
    let mut e: Option<(f64, f64, f64, f64)> = None;
    for s in scenes {
        for solid in &s.solids {
            for t in &solid.triangles {
                for p in clip_to_band(t, band[0], band[1]) {
                    e = Some(match e {
                        None => (p[0], p[1], p[0], p[1]),
                        Some((a, b, c, d)) => (a.min(p[0]), b.min(p[1]), c.max(p[0]), d.max(p[1])),
                    });
                }
            }
        }
    }
    e
}

/// Rasterises what the solids occupy inside the height band onto `frame`'s grid (whose cells
/// start FREE): every cell that a solid's surface crosses inside the band (conservatively:
/// the cell's square meets the clipped triangle), plus the inside of every solid's horizontal
/// cross-sections at heights through the band (even-odd rule at cell centres, per solid, at
/// most 0.1 m apart and at the middle of the solid's part in the band). A solid box is thus
/// filled, a hollow enclosure (two wall faces) keeps its inside free, and floor paint or a
/// roof outside the band leaves nothing.
pub fn footprint_grid(scene: &SdfScene, spec: &FootprintSpec, frame: &MapInfo) -> MapInfo {
    let mut out = frame.clone();
    let (w, h, s) = (out.grid.width, out.grid.height, out.cell_size);
    let (ox, oy) = (out.origin_x, out.origin_y);
    let [z0, z1] = spec.band;
    let cell_range = |lo: f64, hi: f64, o: f64, n: usize| -> (usize, usize) {
        let a = ((lo - o) / s).floor().max(0.0) as usize;
        let b = (((hi - o) / s).floor() + 1.0).clamp(0.0, n as f64) as usize;
        (a.min(n), b)
    };
    for solid in &scene.solids {
        let (lo, hi) = solid.z_range();
        if hi < z0 || lo > z1 {
            continue;
        }
        // Surfaces inside the band.
        for t in &solid.triangles {
            let poly = clip_to_band(t, z0, z1);
            if poly.is_empty() {
                continue;
            }
            let (mut ax, mut ay, mut bx, mut by) = (f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY);
            for p in &poly {
                ax = ax.min(p[0]);
                ay = ay.min(p[1]);
                bx = bx.max(p[0]);
                by = by.max(p[1]);
            }
            let (c0, c1) = cell_range(ax, bx, ox, w);
            let (r0, r1) = cell_range(ay, by, oy, h);
            for r in r0..r1 {
                for c in c0..c1 {
                    if out.grid.get(c, r) != codes::OCCUPIED
                        && polygon_meets_square(&poly, ox + c as f64 * s, oy + r as f64 * s, s)
                    {
                        out.grid.set(c, r, codes::OCCUPIED);
                    }
                }
            }
        }
        // Cross-sections.
        let (a, b) = (lo.max(z0), hi.min(z1));
        let n = (((b - a) / 0.1).ceil() as usize).max(1);
        let mut heights: Vec<f64> = (0..n).map(|k| a + (k as f64 + 0.5) * (b - a) / n as f64).collect();
        heights.push(0.5 * (a + b));
        for z in heights {
            // A hair off any vertex height, so that no vertex lies on the plane.
            let z = z + 1.234_567e-7;
            let mut segs: Vec<[f64; 4]> = Vec::new();
            for t in &solid.triangles {
                let mut pts = Vec::with_capacity(2);
                for i in 0..3 {
                    let (p, q) = (t[i], t[(i + 1) % 3]);
                    if (p.z < z) != (q.z < z) {
                        let u = (z - p.z) / (q.z - p.z);
                        pts.push([p.x + (q.x - p.x) * u, p.y + (q.y - p.y) * u]);
                    }
                }
                if pts.len() == 2 {
                    segs.push([pts[0][0], pts[0][1], pts[1][0], pts[1][1]]);
                }
            }
            if segs.is_empty() {
                continue;
            }
            let (sy0, sy1) = segs
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, u), g| (l.min(g[1]).min(g[3]), u.max(g[1]).max(g[3])));
            let (r0, r1) = cell_range(sy0, sy1, oy, h);
            let mut xs: Vec<f64> = Vec::new();
            for r in r0..r1 {
                let yc = oy + (r as f64 + 0.5) * s;
                xs.clear();
                for g in &segs {
                    if (g[1] <= yc) != (g[3] <= yc) {
                        xs.push(g[0] + (g[2] - g[0]) * (yc - g[1]) / (g[3] - g[1]));
                    }
                }
                if xs.len() < 2 || xs.len() % 2 == 1 {
                    // An open cross-section (a mesh with holes) fills nothing on this row.
                    continue;
                }
                xs.sort_by(f64::total_cmp);
                for pair in xs.chunks(2) {
                    let c0 = ((pair[0] - ox) / s - 0.5).ceil().max(0.0) as usize;
                    let c1 = (((pair[1] - ox) / s - 0.5).floor() + 1.0).clamp(0.0, w as f64) as usize;
                    for c in c0.min(w)..c1 {
                        out.grid.set(c, r, codes::OCCUPIED);
                    }
                }
            }
        }
    }
    out
}

/// A FREE grid at `resolution` over an extent, its origin on a multiple of the resolution
/// (so grids of the same resolution line up cell for cell), one cell of margin on each side.
pub fn grid_frame(extent: (f64, f64, f64, f64), resolution: f64, path: &Path) -> InputResult<MapInfo> {
    let (ax, ay, bx, by) = extent;
    let c0 = (ax / resolution).floor() - 1.0;
    let r0 = (ay / resolution).floor() - 1.0;
    let c1 = (bx / resolution).ceil() + 1.0;
    let r1 = (by / resolution).ceil() + 1.0;
    let (w, h) = (c1 - c0, r1 - r0);
    if !(w * h <= crate::map::MAX_GRID_CELLS as f64) {
        return Err(InputError::new(
            path,
            format!(
                "the world spans {:.1} m × {:.1} m: at {resolution} m that is {w} × {h} cells, above the limit of {}",
                bx - ax,
                by - ay,
                crate::map::MAX_GRID_CELLS
            ),
        ));
    }
    Ok(MapInfo {
        grid: Grid::filled(w as usize, h as usize, codes::FREE),
        origin_x: c0 * resolution,
        origin_y: r0 * resolution,
        cell_size: resolution,
    })
}
