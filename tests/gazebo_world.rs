//! Gazebo SDF worlds: pose composition, includes and their errors, mesh units and scale,
//! hollow walls, the height band; the AWS Small Warehouse against the SLAM map of the same
//! building; map_server YAML through a YAML parser; graphs that fit off-lattice layouts.

use orion_sim::episode::PhysicsEpisode;
use orion_sim::map::{codes, compare_registered, load_map_server, MapInfo};
use orion_sim::planner::GreedyPlanner;
use orion_sim::scenario::Scenario;
use orion_sim::world::{gazebo_import, load_world};
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn tempdir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("orion-gazebo-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn write(p: &Path, text: &str) {
    std::fs::create_dir_all(p.parent().unwrap()).unwrap();
    std::fs::write(p, text).unwrap();
}

fn occ(m: &MapInfo, x: f64, y: f64) -> bool {
    let c = ((x - m.origin_x) / m.cell_size).floor() as i64;
    let r = ((y - m.origin_y) / m.cell_size).floor() as i64;
    m.grid.in_bounds(c, r) && m.grid.get(c as usize, r as usize) == codes::OCCUPIED
}

/// A 100 cm cube, corner at the origin, in a COLLADA file with centimetre units and a node
/// that moves it 100 cm along x (so a unit applied to the vertices only would put it 100 m
/// away). `up` is the up axis; `height_along` the axis (in the file) the cube is 3× longer on.
fn collada_cube(up: &str, long_axis: usize) -> String {
    let mut v: Vec<[f64; 3]> = Vec::new();
    for z in [0.0, 100.0] {
        for (x, y) in [(0.0, 0.0), (100.0, 0.0), (100.0, 100.0), (0.0, 100.0)] {
            v.push([x, y, z]);
        }
    }
    for p in &mut v {
        p[long_axis] *= 3.0;
    }
    let floats: Vec<String> = v.iter().flat_map(|p| p.iter().map(|c| format!("{c}"))).collect();
    let faces = "0 1 2 0 2 3 4 6 5 4 7 6 0 5 1 0 4 5 1 6 2 1 5 6 2 7 3 2 6 7 3 4 0 3 7 4";
    format!(
        r##"<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit meter="0.01" name="centimeter"/><up_axis>{up}</up_axis></asset>
  <library_geometries>
    <geometry id="g" name="g"><mesh>
      <source id="g-pos"><float_array id="g-pos-array" count="24">{}</float_array>
        <technique_common><accessor source="#g-pos-array" count="8" stride="3">
          <param name="X" type="float"/><param name="Y" type="float"/><param name="Z" type="float"/>
        </accessor></technique_common></source>
      <vertices id="g-vtx"><input semantic="POSITION" source="#g-pos"/></vertices>
      <triangles count="12"><input semantic="VERTEX" source="#g-vtx" offset="0"/><p>{faces}</p></triangles>
    </mesh></geometry>
  </library_geometries>
  <library_visual_scenes><visual_scene id="s" name="s">
    <node id="n" name="n"><matrix sid="matrix">1 0 0 100 0 1 0 0 0 0 1 0 0 0 0 1</matrix><instance_geometry url="#g"/></node>
  </visual_scene></library_visual_scenes>
  <scene><instance_visual_scene url="#s"/></scene>
</COLLADA>
"##,
        floats.join(" ")
    )
}

/// A hollow square enclosure (outer 4 m, walls 0.2 m thick, 2 m high) as one closed OBJ mesh.
fn obj_enclosure() -> String {
    let mut s = String::new();
    let (o, i) = (2.0, 1.8);
    for z in [0.0, 2.0] {
        for (x, y) in [(-o, -o), (o, -o), (o, o), (-o, o)] {
            s += &format!("v {x} {y} {z}\n");
        }
        for (x, y) in [(-i, -i), (i, -i), (i, i), (-i, i)] {
            s += &format!("v {x} {y} {z}\n");
        }
    }
    // Vertices (1-based): outer bottom 1-4, inner bottom 5-8, outer top 9-12, inner top 13-16.
    let mut quad = |a: usize, b: usize, c: usize, d: usize| s += &format!("f {a} {b} {c}\nf {a} {c} {d}\n");
    for k in 0..4 {
        let n = (k + 1) % 4;
        quad(1 + k, 1 + n, 9 + n, 9 + k); // outer wall
        quad(5 + n, 5 + k, 13 + k, 13 + n); // inner wall
        quad(9 + k, 9 + n, 13 + n, 13 + k); // top ring
        quad(1 + n, 1 + k, 5 + k, 5 + n); // bottom ring
    }
    s
}

const STL_BOX: &str = "solid b
facet normal 0 0 -1
outer loop
vertex 0 0 0
vertex 1 1 0
vertex 1 0 0
endloop
endfacet
facet normal 0 0 -1
outer loop
vertex 0 0 0
vertex 0 1 0
vertex 1 1 0
endloop
endfacet
facet normal 0 0 1
outer loop
vertex 0 0 1
vertex 1 0 1
vertex 1 1 1
endloop
endfacet
facet normal 0 0 1
outer loop
vertex 0 0 1
vertex 1 1 1
vertex 0 1 1
endloop
endfacet
facet normal 0 -1 0
outer loop
vertex 0 0 0
vertex 1 0 0
vertex 1 0 1
endloop
endfacet
facet normal 0 -1 0
outer loop
vertex 0 0 0
vertex 1 0 1
vertex 0 0 1
endloop
endfacet
facet normal 1 0 0
outer loop
vertex 1 0 0
vertex 1 1 0
vertex 1 1 1
endloop
endfacet
facet normal 1 0 0
outer loop
vertex 1 0 0
vertex 1 1 1
vertex 1 0 1
endloop
endfacet
facet normal 0 1 0
outer loop
vertex 1 1 0
vertex 0 1 0
vertex 0 1 1
endloop
endfacet
facet normal 0 1 0
outer loop
vertex 1 1 0
vertex 0 1 1
vertex 1 1 1
endloop
endfacet
facet normal -1 0 0
outer loop
vertex 0 1 0
vertex 0 0 0
vertex 0 0 1
endloop
endfacet
facet normal -1 0 0
outer loop
vertex 0 1 0
vertex 0 0 1
vertex 0 1 1
endloop
endfacet
endsolid b
";

fn model(dir: &Path, name: &str, body: &str) {
    write(
        &dir.join(format!("models/{name}/model.config")),
        "<?xml version=\"1.0\"?>\n<model><name>m</name><sdf version=\"1.6\">model.sdf</sdf></model>\n",
    );
    write(
        &dir.join(format!("models/{name}/model.sdf")),
        &format!("<?xml version=\"1.0\"?>\n<sdf version=\"1.6\">{body}</sdf>\n"),
    );
}

/// A world written from the SDFormat specification: every element the importer reads.
fn synthetic(dir: &Path, band: Option<&str>) -> PathBuf {
    model(
        dir,
        "pillar",
        r#"<model name="pillar"><pose>100 100 0 0 0 0</pose><static>true</static>
             <link name="l"><pose>0 0 1 0 0 0</pose><collision name="c"><geometry><box><size>1 1 2</size></box></geometry></collision></link></model>"#,
    );
    model(
        dir,
        "cube",
        r#"<model name="cube"><static>true</static><link name="l"><collision name="c"><geometry>
             <mesh><uri>model://cube/meshes/cube.dae</uri><scale>2 2 2</scale></mesh></geometry></collision></link></model>"#,
    );
    write(&dir.join("models/cube/meshes/cube.dae"), &collada_cube("Z_UP", 2));
    model(
        dir,
        "yup",
        r#"<model name="yup"><static>true</static><link name="l"><collision name="c"><geometry>
             <mesh><uri>model://yup/meshes/yup.dae</uri></mesh></geometry></collision></link></model>"#,
    );
    write(&dir.join("models/yup/meshes/yup.dae"), &collada_cube("Y_UP", 2));
    write(&dir.join("meshes/enclosure.obj"), &obj_enclosure());
    write(&dir.join("meshes/box.stl"), STL_BOX);
    let world = r#"<?xml version="1.0"?>
<sdf version="1.7"><world name="w">
  <model name="ground"><static>true</static><link name="l"><collision name="c"><geometry>
    <plane><normal>0 0 1</normal><size>100 100</size></plane></geometry></collision></link></model>
  <model name="paint"><static>true</static><link name="l"><collision name="c"><geometry>
    <box><size>6 6 0.01</size></box></geometry></collision></link></model>
  <model name="lamp"><static>true</static><pose>0 0 3.5 0 0 0</pose><link name="l"><collision name="c">
    <geometry><sphere><radius>0.3</radius></sphere></geometry></collision></link></model>
  <model name="crate"><static>true</static><pose>5 0 0 0 0 1.5707963267948966</pose>
    <link name="l"><pose>1 0 0.5 0 0 0</pose><collision name="c"><pose relative_to="l">0 0 0 0 0 0</pose>
      <geometry><box><size>2 0.4 1</size></box></geometry></collision></link></model>
  <model name="tipped"><static>true</static><pose>0 -8 0.5 1.5707963267948966 0 0</pose>
    <link name="l"><collision name="c"><geometry><box><size>1 0.2 3</size></box></geometry></collision></link></model>
  <include><uri>model://pillar</uri><name>pillar_a</name><pose>-5 -5 0 0 0 0</pose></include>
  <model name="wrapper"><pose>8 -6 0 0 0 0</pose><include><uri>model://cube</uri></include></model>
  <include><uri>model://yup</uri><pose>-9 9 0 0 0 0</pose></include>
  <model name="outer"><pose>0 5 0 0 0 0</pose><static>true</static>
    <model name="inner"><pose>2 0 0 0 0 0</pose><link name="l"><collision name="c"><pose>0 0 0.5 0 0 0</pose>
      <geometry><cylinder><radius>0.5</radius><length>1</length></cylinder></geometry></collision></link></model></model>
  <model name="fence"><static>1</static><link name="l"><collision name="c"><geometry><polyline>
    <point>-8 -8</point><point>-7 -8</point><point>-7 -7</point><height>1</height></polyline></geometry></collision></link></model>
  <model name="room"><static>true</static><pose>-5 5 0 0 0 0</pose><link name="l"><collision name="c"><geometry>
    <mesh><uri>meshes/enclosure.obj</uri></mesh></geometry></collision></link></model>
  <model name="stl"><static>true</static><pose>5 -5 0 0 0 0</pose><link name="l"><collision name="c"><geometry>
    <mesh><uri>meshes/box.stl</uri><scale>0.5 2 1</scale></mesh></geometry></collision></link></model>
  <model name="cart"><pose>-3 3 0 0 0 0</pose><link name="l"><collision name="c"><pose>0 0 0.5 0 0 0</pose>
    <geometry><box><size>1 1 1</size></box></geometry></collision></link></model>
</world></sdf>
"#;
    write(&dir.join("world.sdf"), world);
    let band = band.map(|b| format!("height_band = {b}\n")).unwrap_or_default();
    let toml = dir.join("w.toml");
    write(&toml, &format!("[gazebo]\ntruth = \"world.sdf\"\nmodel_path = [\"models\"]\n{band}"));
    toml
}

#[test]
fn a_world_written_from_the_spec_imports_as_its_poses_say() {
    let dir = tempdir("spec");
    let toml = synthetic(&dir, None);
    let imp = gazebo_import(&toml).unwrap().unwrap();
    let m = &imp.truth;
    // Model yaw 90° turns the link offset (1, 0) into (0, 1) and the 2 m × 0.4 m box upright.
    assert!(occ(m, 5.0, 1.0) && occ(m, 5.0, 1.9) && occ(m, 5.0, 0.1));
    assert!(!occ(m, 6.5, 0.0) && !occ(m, 5.5, 1.0), "the crate must not lie along x");
    // Roll 90° stands the 0.2 m-thick 3 m-long box on its side: 1 m × 3 m on the floor.
    assert!(occ(m, 0.0, -9.3) && occ(m, 0.0, -6.7) && !occ(m, 0.0, -10.0));
    // The include's pose replaces the model file's own (100, 100).
    assert!(occ(m, -5.0, -5.0) && occ(m, -4.6, -5.4));
    // Nested models compose: outer (0, 5) + inner (2, 0); cylinder radius 0.5.
    assert!(occ(m, 2.0, 5.0) && occ(m, 2.4, 5.0) && !occ(m, 2.7, 5.0));
    // Polyline: the triangle (-8,-8), (-7,-8), (-7,-7), filled.
    assert!(occ(m, -7.2, -7.8) && !occ(m, -7.8, -7.2));
    // COLLADA: centimetres apply to the node's translation too (x 1–2 m), then <scale> 2 and
    // the wrapper's pose (8, -6): x 10–12, y -6…-4.
    assert!(occ(m, 11.0, -5.0) && occ(m, 10.1, -4.1) && !occ(m, 9.7, -5.0) && !occ(m, 12.3, -5.0));
    // Y_UP: the file's 3× longer z axis becomes −y on the floor.
    assert!(occ(m, -7.5, 7.0) && occ(m, -7.5, 6.3), "Y_UP mesh not turned Z up");
    assert!(!occ(m, -7.5, 9.5));
    // STL (metres) with a non-uniform scale: 0.5 m × 2 m at (5, -5).
    assert!(occ(m, 5.25, -3.2) && !occ(m, 5.7, -4.0) && !occ(m, 5.25, -2.7));
    // A hollow enclosure stays hollow; its walls are there.
    assert!(occ(m, -5.0 + 1.9, 5.0) && occ(m, -5.0, 5.0 - 1.9));
    assert!(!occ(m, -5.0, 5.0) && !occ(m, -4.0, 6.0), "the enclosure was filled");
    // Floor paint, the ground plane and a lamp at 3.5 m leave nothing.
    assert!(!occ(m, 0.0, 0.0) && !occ(m, 2.5, 2.5));
    // A non-static model is a fixed obstacle, with a warning naming it.
    assert!(occ(m, -3.0, 3.0));
    let w = load_world(&toml).unwrap();
    assert!(w.notes.iter().any(|n| n.contains("\"cart\"") && n.contains("not static")), "{:?}", w.notes);
    assert_eq!(w.notes.len(), 1, "{:?}", w.notes);
    // The bounds follow the geometry (the pillar's own pose of 100 m is not used).
    assert!(w.bounds.max_x < 13.0 && w.bounds.max_y < 10.0 && w.bounds.min_x > -10.0, "{:?}", w.bounds);
}

#[test]
fn the_height_band_selects_what_a_robot_meets() {
    let dir = tempdir("band");
    let low = gazebo_import(&synthetic(&dir, Some("[0.0, 0.3]"))).unwrap().unwrap().truth;
    // Floor paint (z ±0.005) is inside a band from 0: now an obstacle.
    assert!(occ(&low, 0.0, 0.0));
    let high = gazebo_import(&synthetic(&dir, Some("[3.0, 4.0]"))).unwrap().unwrap().truth;
    // Only the lamp (a sphere of 0.3 m at 3.5 m) and the 6 m-tall scaled cube remain.
    assert!(occ(&high, 0.0, 0.0) && occ(&high, 11.0, -5.0));
    assert!(!occ(&high, 5.0, 1.0) && !occ(&high, -5.0, -5.0) && !occ(&high, -3.0, 3.0));
    // The lamp's footprint is its widest circle (r 0.3 m), within the cells its edge touches.
    let mut near = 0usize;
    for r in 0..high.grid.height {
        for c in 0..high.grid.width {
            let x = high.origin_x + (c as f64 + 0.5) * high.cell_size;
            let y = high.origin_y + (r as f64 + 0.5) * high.cell_size;
            near += (x.hypot(y) < 1.0 && high.grid.get(c, r) == codes::OCCUPIED) as usize;
        }
    }
    let area = near as f64 * high.cell_size.powi(2);
    assert!(area > std::f64::consts::PI * 0.09 && area < std::f64::consts::PI * 0.4f64.powi(2), "lamp area {area}");
}

fn error_of(toml: &Path) -> String {
    load_world(toml).unwrap_err().to_string()
}

#[test]
fn include_and_geometry_errors_name_the_uri_and_where_it_was_looked_for() {
    let dir = tempdir("err");
    let toml = synthetic(&dir, None);
    let sdf = dir.join("world.sdf");
    let base = std::fs::read_to_string(&sdf).unwrap();
    let with = |from: &str, to: &str| {
        assert!(base.contains(from), "{from}");
        std::fs::write(&sdf, base.replace(from, to)).unwrap();
        let e = error_of(&toml);
        std::fs::write(&sdf, &base).unwrap();
        e
    };
    let e = with("model://pillar", "model://nowhere");
    assert!(e.contains("model://nowhere") && e.contains(&dir.join("models").display().to_string()), "{e}");
    assert!(e.contains("world.sdf") && e.contains("line"), "{e}");
    let e = with("meshes/box.stl", "meshes/missing.stl");
    assert!(e.contains("meshes/missing.stl") && e.contains("not found"), "{e}");
    let e = with("<sphere><radius>0.3</radius></sphere>", "<heightmap><uri>h.png</uri></heightmap>");
    assert!(e.contains("<heightmap>") && e.contains("not supported"), "{e}");
    let e = with("relative_to=\"l\"", "relative_to=\"elsewhere\"");
    assert!(e.contains("relative_to=\"elsewhere\""), "{e}");
    let e = with("<box><size>6 6 0.01</size></box>", "<box><size>6 NaN 0.01</size></box>");
    assert!(e.contains("finite numbers"), "{e}");
    // An include cycle ends at the nesting limit.
    model(&dir, "loop", r#"<model name="loop"><include><uri>model://loop</uri></include></model>"#);
    let e = with("model://pillar", "model://loop");
    assert!(e.contains("nest deeper"), "{e}");
    // The CLI turns these into one line and exit 2.
    std::fs::write(&sdf, base.replace("model://pillar", "model://nowhere")).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_orion-sim")).args(["map"]).arg(&toml).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim().lines().count(), 1, "{err}");
}

#[test]
fn the_roof_vanishes_and_both_shipped_world_files_give_the_same_floor() {
    let r = root();
    let with_roof = tempdir("roof").join("roof.toml");
    let m = r.join("worlds/gazebo/aws_small_warehouse");
    write(
        &with_roof,
        &format!(
            "[gazebo]\ntruth = \"{}\"\nmodel_path = [\"{}\"]\n",
            m.join("worlds/small_warehouse.world").display(),
            m.join("models").display()
        ),
    );
    let a = gazebo_import(&with_roof).unwrap().unwrap();
    let b = gazebo_import(&r.join("worlds/aws_small_warehouse.toml")).unwrap().unwrap();
    assert!(a.truth_scene.solids.iter().any(|s| s.model.contains("RoofB")), "the roof is in that file");
    assert_eq!(a.truth.grid.data, b.truth.grid.data);
    assert_eq!((a.truth.origin_x, a.truth.origin_y), (b.truth.origin_x, b.truth.origin_y));
}

/// The imported Small Warehouse against the SLAM map a robot made of the same building
/// (worlds/gazebo/aws_small_warehouse_slam, 0.05 m cells), compared over the SLAM map's known
/// cells after the best shift within ±0.3 m (the SLAM frame is not the world
/// frame to the centimetre).
///
/// A 2D SLAM map is what one LiDAR plane saw, so the world is cut at the plane's height
/// (0.17–0.20 m) for this check. Measured: shift (−0.10, −0.15) m; occupied IoU 0.339 cell for
/// cell and 0.719 within one cell; free IoU 0.957. What differs: SLAM walls are 1–2 cells
/// thick and jagged where the collision meshes are straight; rack interiors and crates are
/// unknown in SLAM (not compared) but solid in the meshes; a few SLAM returns are people or
/// objects the world files do not have. With the default body band (0.05–2 m) the racks and
/// the tall west shelf are solid blocks where the LiDAR plane saw through them: 0.163 within
/// one cell, free 0.732.
#[test]
fn the_small_warehouse_agrees_with_its_slam_map() {
    let slam = load_map_server(&root().join("worlds/gazebo/aws_small_warehouse_slam/map.yaml")).unwrap();
    let dir = tempdir("slam");
    let m = root().join("worlds/gazebo/aws_small_warehouse");
    let world = |band: &str| {
        let p = dir.join(format!("w{}.toml", band.len()));
        write(
            &p,
            &format!(
                "[gazebo]\ntruth = \"{}\"\nmodel_path = [\"{}\"]\nheight_band = {band}\n",
                m.join("worlds/no_roof_small_warehouse.world").display(),
                m.join("models").display()
            ),
        );
        gazebo_import(&p).unwrap().unwrap().truth
    };
    let plane = world("[0.17, 0.2]");
    let ((dx, dy), a) = compare_registered(&plane, &slam, 1, 6);
    assert!(dx.abs() <= 0.25 && dy.abs() <= 0.25, "shift ({dx}, {dy})");
    assert!(a.cells > 90_000, "{}", a.cells);
    assert!(a.occupied_iou_tolerant >= 0.65, "occupied IoU within one cell {}", a.occupied_iou_tolerant);
    assert!(a.occupied_iou >= 0.30, "occupied IoU {}", a.occupied_iou);
    assert!(a.free_iou >= 0.93, "free IoU {}", a.free_iou);
    let body = world("[0.05, 2.0]");
    let (_, b) = compare_registered(&body, &slam, 1, 6);
    assert!(b.free_iou >= 0.70 && b.free_iou < a.free_iou, "body band free IoU {}", b.free_iou);
}

#[test]
fn map_server_yaml_with_quoted_paths_and_block_lists_and_png_images() {
    let slam = root().join("worlds/gazebo/aws_small_warehouse_slam");
    let dir = tempdir("yaml");
    std::fs::copy(slam.join("map_rotated.png"), dir.join("the map.png")).unwrap();
    write(
        &dir.join("m.yaml"),
        "# saved by a SLAM tool\nimage: \"the map.png\"\nresolution: 0.050000\norigin:\n  - -7.000\n  - -10.5\n  - 0.0\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\nmode: trinary\n",
    );
    let a = load_map_server(&dir.join("m.yaml")).unwrap();
    let b = load_map_server(&slam.join("map.yaml")).unwrap();
    assert_eq!(a.grid.data, b.grid.data);
    assert_eq!((a.origin_x, a.origin_y, a.cell_size), (-7.0, -10.5, 0.05));
    assert_eq!((a.grid.width, a.grid.height), (286, 423));
    write(&dir.join("bad.yaml"), "image: [unclosed\n");
    let e = load_map_server(&dir.join("bad.yaml")).unwrap_err().to_string();
    assert!(e.contains("bad.yaml") && e.contains("line"), "{e}");
    write(
        &dir.join("o.yaml"),
        "image: x.png\nresolution: 0.05\norigin: [1, 2]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.2\n",
    );
    let e = load_map_server(&dir.join("o.yaml")).unwrap_err().to_string();
    assert!(e.contains("origin"), "{e}");
}

fn run_all_arrive(scenario: &Path) -> serde_json::Value {
    let loaded = Scenario::load_all(scenario).unwrap();
    let mut ep = PhysicsEpisode::new(loaded).unwrap();
    let fitted = ep.belief.combined.fitted_count();
    let r = ep.run(&mut GreedyPlanner, |_| Ok(())).unwrap();
    let mut v = serde_json::to_value(&r).unwrap();
    v["fitted_nodes_at_start"] = fitted.into();
    v
}

fn check_arrived(v: &serde_json::Value, what: &str) {
    for (i, r) in v["robots"].as_array().unwrap().iter().enumerate() {
        assert_eq!(r["success"], true, "{what}: robot {i} did not arrive: {r}");
        assert_eq!(r["shelf_contacts"], 0, "{what}: robot {i}: {r}");
        assert_eq!(r["robot_contacts"], 0, "{what}: robot {i}: {r}");
    }
}

/// Off-lattice rack warehouses from the generator, aisles 2.4, 3.2 and 4.0 m wide: four AMRs
/// from the docks to targets on aisle centre lines all arrive without contact. (Aisles start
/// from the walls, so no lattice line runs inside them with the footprint's clearance: every
/// node there is fitted.)
#[test]
fn generated_rack_warehouses_of_any_aisle_width_are_driveable() {
    use orion_sim::world::generate::{aisle_centres, warehouse_layout, warehouse_toml, WarehouseParams};
    let dir = tempdir("racks");
    for aisle in [2.4, 3.2, 4.0] {
        let p = WarehouseParams { aisle, seed: 5, ..Default::default() };
        let layout = warehouse_layout(&p).unwrap();
        let world = dir.join(format!("w{aisle}.toml"));
        std::fs::write(&world, warehouse_toml(&layout, "test")).unwrap();
        let ys = aisle_centres(&layout);
        assert!(ys.len() >= 3, "{ys:?}");
        let robot = root().join("robots/amr.urdf");
        let mut sc = format!(
            "name = \"racks\"\nworld = \"{}\"\nseed = 2\ntime_limit = 300.0\nmap_resolution = 0.2\n\
             waypoint_tolerance = 0.3\ndecision_timeout = 30.0\n[planner]\nname = \"greedy\"\n",
            world.display()
        );
        let n = ys.len();
        let targets = [(10.0, ys[0]), (30.0, ys[1]), (16.0, ys[2 % n]), (40.0, ys[n - 1])];
        for (k, (tx, ty)) in targets.iter().enumerate() {
            sc += &format!(
                "[[robots]]\nurdf = \"{}\"\nstart = [{}, 3.0, 1.5708]\ntarget = [{tx}, {ty}]\n",
                robot.display(),
                4.0 + 8.0 * k as f64
            );
        }
        let path = dir.join(format!("s{aisle}.toml"));
        std::fs::write(&path, sc).unwrap();
        let v = run_all_arrive(&path);
        check_arrived(&v, &format!("aisle {aisle} m"));
        assert!(v["fitted_nodes_at_start"].as_u64().unwrap() >= 20, "aisle {aisle}: {}", v["fitted_nodes_at_start"]);
    }
}

/// The shipped scenarios of real and generated buildings: every robot arrives, 0 contacts, and
/// the same seed gives the same run.
#[test]
fn shipped_building_scenarios_succeed_and_repeat() {
    for s in ["aws_small_warehouse", "aws_small_warehouse_slam", "rack_warehouse_4robots", "office_turtlebot3"] {
        let p = root().join(format!("scenarios/{s}.toml"));
        let a = run_all_arrive(&p);
        check_arrived(&a, s);
        let b = run_all_arrive(&p);
        assert_eq!(a, b, "{s}: the same seed must give the same run");
    }
}

/// A prior world that is out of date (the ORION Gazebo setup: truth and prior as two worlds):
/// the crate is not in the prior, and a box is in the prior only.
#[test]
fn a_prior_world_differs_from_the_truth_where_its_files_differ() {
    let dir = tempdir("prior");
    let toml = synthetic(&dir, None);
    let truth = std::fs::read_to_string(dir.join("world.sdf")).unwrap();
    let start = truth.find("<model name=\"crate\">").unwrap();
    let end = start + truth[start..].find("</model>").unwrap() + "</model>".len();
    let prior = format!(
        "{}<model name=\"ghost\"><static>true</static><pose>8 8 0.5 0 0 0</pose><link name=\"l\"><collision name=\"c\">\
         <geometry><box><size>1 1 1</size></box></geometry></collision></link></model>{}",
        &truth[..start],
        &truth[end..]
    );
    write(&dir.join("prior.sdf"), &prior);
    let text = std::fs::read_to_string(&toml)
        .unwrap()
        .replace("truth = \"world.sdf\"\n", "truth = \"world.sdf\"\nprior = \"prior.sdf\"\n");
    write(&toml, &text);
    let imp = gazebo_import(&toml).unwrap().unwrap();
    assert!(occ(&imp.truth, 5.0, 1.0) && !occ(&imp.prior, 5.0, 1.0), "the crate is in the truth only");
    assert!(!occ(&imp.truth, 8.0, 8.0) && occ(&imp.prior, 8.0, 8.0), "the ghost is in the prior only");
    assert_eq!((imp.truth.grid.width, imp.truth.origin_x), (imp.prior.grid.width, imp.prior.origin_x));
    let w = load_world(&toml).unwrap();
    assert_ne!(w.shelves, w.prior);
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_orion-sim"))
        .args(["map"])
        .arg(&toml)
        .arg("--png")
        .arg(dir.join("d.png"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("only in the truth") && text.contains("\"cart\""), "{text}");
    assert!(orion_sim::map::read_grey_png(&dir.join("d.png")).is_err(), "an RGB drawing, not a grey map");
    assert!(std::fs::metadata(dir.join("d.png")).unwrap().len() > 100);
}
