//! Real robot descriptions: the xacro subset, gz-sim tags in a URDF, a URDF paired with its
//! gz-sim model, SDF-only robots, scenario overrides and the defaults a model used. The
//! TurtleBot3 Burger's expected numbers are the ones written in its upstream files.

use orion_sim::robot::{
    load_robot, load_sdf_robot, load_urdf_with_model, parse_robot, parse_sdf_robot, xacro, Footprint, RobotDescription,
    DEFAULT_MAX_SPEED,
};
use orion_sim::scenario::Scenario;
use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn burger_dir() -> PathBuf {
    root().join("robots/turtlebot3")
}

fn burger_urdf() -> PathBuf {
    burger_dir().join("turtlebot3_burger.urdf")
}

fn burger_sdf() -> PathBuf {
    burger_dir().join("turtlebot3_burger.model.sdf")
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() < 1e-9
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("orion-sim-descriptions-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

const XACRO_NS: &str = "xmlns:xacro=\"http://ros.org/wiki/xacro\"";

fn expand(body: &str, args: &[(&str, &str)]) -> Result<String, String> {
    let text = format!("<robot name=\"r\" {XACRO_NS}>{body}</robot>");
    let args: Vec<(String, String)> = args.iter().map(|(a, b)| (a.to_string(), b.to_string())).collect();
    xacro::expand(Path::new("robots/r.urdf.xacro"), &text, &args).map_err(|e| e.to_string())
}

// ---------------------------------------------------------------- xacro

#[test]
fn xacro_args_properties_and_substitution() {
    let body = r#"<xacro:arg name="prefix" default="tb_"/><xacro:arg name="empty" default=""/>
<xacro:property name="p" value="$(arg prefix)"/><xacro:property name="e" value="$(arg empty)"/>
<link name="${p}base_link"/><link name="${e}scan"/><t>$${literal} $(arg prefix)</t>"#;
    let out = expand(body, &[]).unwrap();
    assert!(out.contains("<link name=\"tb_base_link\"/>"), "{out}");
    assert!(out.contains("<link name=\"scan\"/>"), "{out}");
    assert!(out.contains("<t>${literal} tb_</t>"), "{out}");
    assert!(!out.contains("xacro"), "no xacro left: {out}");
    // A given value wins over the default.
    let out = expand(body, &[("prefix", "r1/")]).unwrap();
    assert!(out.contains("<link name=\"r1/base_link\"/>"), "{out}");
}

#[test]
fn xacro_arithmetic_follows_python() {
    let body = r#"<xacro:property name="r" value="0.033"/><xacro:property name="sep" value="${2 * 0.08}"/>
<xacro:property name="n" value="360"/>
<v a="${r * 2}" b="${255/255} ${108/255}" c="${(sep + 0.04) / 2}" d="${-r}" e="${n * 2}" f="${pi / 2}" g="${n / 4}" h="${1e-3 * 2}"/>"#;
    let out = expand(body, &[]).unwrap();
    let attr = |name: &str| -> String {
        let at = out.find(&format!(" {name}=\"")).unwrap() + name.len() + 3;
        out[at..at + out[at..].find('"').unwrap()].to_string()
    };
    assert_eq!(attr("a"), "0.066");
    assert_eq!(attr("b"), "1.0 0.4235294117647059", "true division, Python float repr");
    assert_eq!(attr("c").parse::<f64>().unwrap(), (2.0 * 0.08 + 0.04) / 2.0);
    assert_eq!(attr("d"), "-0.033");
    assert_eq!(attr("e"), "720", "int * int stays an int");
    assert_eq!(attr("f").parse::<f64>().unwrap(), std::f64::consts::FRAC_PI_2);
    assert_eq!(attr("g"), "90.0");
    assert_eq!(attr("h").parse::<f64>().unwrap(), 2e-3);
}

#[test]
fn xacro_blocks_and_conditionals() {
    let body = r#"<xacro:property name="use_lidar" value="true"/><xacro:property name="z" value="0.2"/>
<xacro:property name="origin_block"><origin xyz="0 0 ${z}" rpy="0 0 0"/></xacro:property>
<xacro:if value="${use_lidar}"><lidar/></xacro:if><xacro:unless value="$(arg gps)"><nogps/></xacro:unless>
<xacro:arg name="gps" default="false"/>
<joint name="j"><xacro:insert_block name="origin_block"/></joint>"#;
    // The arg is declared after its use: an error naming it.
    let e = expand(body, &[]).unwrap_err();
    assert!(e.contains("$(arg gps)"), "{e}");
    let body = body.replace("<xacro:arg name=\"gps\" default=\"false\"/>", "");
    let body = format!("<xacro:arg name=\"gps\" default=\"false\"/>{body}");
    let out = expand(&body, &[]).unwrap();
    assert!(out.contains("<lidar/>") && out.contains("<nogps/>"), "{out}");
    assert!(out.contains("<joint name=\"j\"><origin xyz=\"0 0 0.2\" rpy=\"0 0 0\"/></joint>"), "{out}");
    let out = expand(&body, &[("gps", "true")]).unwrap();
    assert!(!out.contains("<nogps/>"), "{out}");
}

#[test]
fn xacro_includes_relative_files_and_package_files_placed_beside() {
    let d = tmp("include");
    std::fs::create_dir_all(d.join("parts")).unwrap();
    std::fs::write(
        d.join("parts/sizes.xacro"),
        format!("<robot {XACRO_NS}><xacro:property name=\"half\" value=\"${{width / 2}}\"/></robot>"),
    )
    .unwrap();
    // A ROS-style include through a package: resolved from beside the including file.
    std::fs::write(
        d.join("common_properties.urdf"),
        format!("<robot name=\"props\" {XACRO_NS}><material name=\"orange\"><color rgba=\"${{255/255}} 0 0 1\"/></material></robot>"),
    )
    .unwrap();
    let main = format!(
        r#"<robot name="r" {XACRO_NS}><xacro:property name="width" value="0.3"/>
<xacro:include filename="parts/sizes.xacro"/>
<xacro:include filename="$(find my_description)/urdf/common_properties.urdf"/>
<link name="base_link"><collision><geometry><box size="0.4 ${{half * 2}} 0.1"/></geometry></collision></link></robot>"#
    );
    let p = d.join("r.urdf.xacro");
    std::fs::write(&p, &main).unwrap();
    let out = xacro::expand(&p, &main, &[]).unwrap();
    assert!(out.contains("<box size=\"0.4 0.3 0.1\"/>"), "{out}");
    assert!(out.contains("<material name=\"orange\"><color rgba=\"1.0 0 0 1\"/></material>"), "{out}");

    // The same include without the file beside: a clear error naming the package.
    std::fs::remove_file(d.join("common_properties.urdf")).unwrap();
    let e = xacro::expand(&p, &main, &[]).unwrap_err().to_string();
    assert!(e.starts_with(&p.display().to_string()), "{e}");
    assert!(e.contains("xacro:include") && e.contains("my_description") && e.contains("common_properties.urdf"), "{e}");
    let pkg = main.replace("$(find my_description)/urdf", "package://my_description/urdf");
    let e = xacro::expand(&p, &pkg, &[]).unwrap_err().to_string();
    assert!(e.contains("ROS package \"my_description\""), "{e}");

    // An error inside an included file names that file.
    std::fs::write(d.join("parts/sizes.xacro"), format!("<robot {XACRO_NS}><xacro:macro name=\"m\"/></robot>"))
        .unwrap();
    let e = xacro::expand(&p, &main, &[]).unwrap_err().to_string();
    assert!(e.starts_with(&d.join("parts/sizes.xacro").display().to_string()), "{e}");
    assert!(e.contains("xacro:macro[m]"), "{e}");

    // A file including itself ends with an error, not a stack overflow.
    let selfish = format!("<robot {XACRO_NS}><xacro:include filename=\"loop.xacro\"/></robot>");
    std::fs::write(d.join("loop.xacro"), &selfish).unwrap();
    let e = xacro::expand(&d.join("loop.xacro"), &selfish, &[]).unwrap_err().to_string();
    assert!(e.contains("includes nest deeper"), "{e}");
}

#[test]
fn xacro_beyond_the_subset_is_an_error_naming_file_and_construct() {
    for (body, needle) in [
        ("<xacro:macro name=\"wheel\" params=\"side\"><link name=\"${side}\"/></xacro:macro>", "xacro:macro[wheel]"),
        ("<xacro:wheel side=\"left\"/>", "xacro:wheel: a macro call"),
        ("<link name=\"$(eval 1 + 2)\"/>", "$(eval …)"),
        ("<link name=\"$(env HOME)\"/>", "$(env …)"),
        ("<link name=\"${radians(90)}\"/>", "function call radians(…)"),
        ("<link name=\"${2 ** 3}\"/>", "operator `**`"),
        ("<link name=\"${1 == 1}\"/>", "`=="),
        ("<link name=\"${missing}\"/>", "no property named \"missing\""),
        ("<link name=\"$(arg nope)\"/>", "$(arg nope)"),
        (
            "<xacro:property name=\"a\" value=\"${b}\"/><xacro:property name=\"b\" value=\"${a}\"/><l v=\"${a}\"/>",
            "refers back to itself",
        ),
        ("<l v=\"${'text' * 2}\"/>", "cannot apply `*`"),
        ("<l v=\"${1/0}\"/>", "division by zero"),
        ("<l v=\"${1\"/>", "unclosed ${"),
        ("<l v=\"ü$(arg\"/>", "unclosed $("),
        ("<l v=\"${ü}\"/>", "no property named \"ü\""),
        ("<xacro:include filename=\"nowhere.xacro\"/>", "xacro:include[nowhere.xacro]: cannot read"),
        ("<xacro:element xacro:name=\"x\"/>", "xacro:element"),
    ] {
        let e = expand(body, &[]).unwrap_err();
        assert!(e.starts_with("robots/r.urdf.xacro: "), "{body}: {e}");
        assert!(e.contains(needle), "{body}: `{needle}` missing in {e}");
        assert_eq!(e.lines().count(), 1, "{e}");
    }
}

#[test]
fn a_xacro_error_in_a_scenario_robot_exits_2_with_one_line() {
    let d = tmp("cli-xacro");
    std::fs::copy(root().join("worlds/office_30x10.toml"), d.join("office.toml")).unwrap();
    let urdf = std::fs::read_to_string(burger_urdf())
        .unwrap()
        .replace("<link name=\"${namespace}imu_link\"/>", "<xacro:macro name=\"imu\"/>");
    std::fs::write(d.join("bot.urdf"), urdf).unwrap();
    std::fs::copy(burger_sdf(), d.join("bot.sdf")).unwrap();
    std::fs::write(
        d.join("s.toml"),
        "world = \"office.toml\"\nseed = 1\ntime_limit = 10.0\n[planner]\nname = \"greedy\"\n[[robots]]\nurdf = \"bot.urdf\"\ngazebo_model = \"bot.sdf\"\nstart = [1.5, 5.0, 0.0]\n",
    )
    .unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_orion-sim")).arg("run").arg(d.join("s.toml")).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(err.contains("bot.urdf") && err.contains("xacro:macro[imu]"), "{err}");
}

// ---------------------------------------------------------------- the TurtleBot3 Burger

#[test]
fn burger_urdf_with_its_gz_model() {
    let m = load_urdf_with_model(&burger_urdf(), &burger_sdf()).unwrap();
    assert_eq!(m.name, "turtlebot3_burger");
    assert_eq!(m.gazebo_model.as_deref(), Some(burger_sdf().as_path()));
    // Links from the URDF: the 0.140 m × 0.140 m base box, 0.032 m behind base_link.
    match m.footprint {
        Footprint::Rect { offset, size_x, size_y } => {
            assert!(close(size_x, 0.140) && close(size_y, 0.140));
            assert!(close(offset.x, -0.032) && close(offset.y, 0.0) && close(offset.yaw, 0.0));
        }
        other => panic!("expected the base box, got {other:?}"),
    }
    // URDF masses: base, two wheels, caster, LiDAR.
    assert!(close(m.mass, 8.2573504e-01 + 2.0 * 2.8498940e-02 + 0.005 + 0.114));
    // Drive from the gz-sim plugin.
    assert!(close(m.drive.wheel_separation, 0.160));
    assert!(close(m.drive.wheel_radius, 0.033));
    assert!(close(m.drive.max_wheel_accel, 1.0), "max_linear_acceleration");
    assert!(close(m.drive.max_wheel_speed, DEFAULT_MAX_SPEED), "no velocity limit anywhere");
    // LiDAR from the model's gpu_lidar.
    let l = &m.lidar;
    assert_eq!(l.frame, "base_scan");
    assert_eq!(l.samples, 360);
    assert!(close(l.min_angle, 0.0) && close(l.max_angle, 6.28));
    assert!(close(l.range_min, 0.12) && close(l.range_max, 3.5) && close(l.range_resolution, 0.015));
    assert!(close(l.update_rate, 5.0));
    assert!(close(l.noise_mean, 0.0) && close(l.noise_stddev, 0.01));
    // Sensor pose -0.032 0 0.171 in the model frame (= base_footprint), base_link 0.010 above.
    assert!(close(l.pose.x, -0.032) && close(l.pose.y, 0.0) && close(l.pose.yaw, 0.0));
    assert!(close(l.height, 0.161));
    assert_eq!(
        m.defaults_used,
        vec!["max_wheel_speed=1.0 m/s (no <max_linear_velocity> in the diff-drive plugin, no <limit velocity> on the wheel joints)"]
    );
    assert_eq!(
        m.provenance_line("robot_0"),
        "robot_0 (turtlebot3_burger): defaults used: max_wheel_speed=1.0 m/s (no <max_linear_velocity> in the diff-drive plugin, no <limit velocity> on the wheel joints)"
    );
}

#[test]
fn burger_urdf_alone_says_where_the_lidar_is() {
    let e = load_robot(&burger_urdf()).unwrap_err().to_string();
    assert!(e.starts_with(&burger_urdf().display().to_string()), "{e}");
    assert!(e.contains("the LiDAR is required") && e.contains("gazebo_model"), "{e}");
}

#[test]
fn burger_sdf_model_alone() {
    let m = load_sdf_robot(&burger_sdf()).unwrap();
    let u = load_urdf_with_model(&burger_urdf(), &burger_sdf()).unwrap();
    assert_eq!(m.name, "turtlebot3_burger");
    assert_eq!(m.footprint, u.footprint, "the model's base_collision box matches the URDF's in the plane");
    assert_eq!(m.drive, u.drive);
    assert_eq!(m.lidar.pose, u.lidar.pose);
    assert!(close(m.lidar.height, 0.171), "base_link sits at the model origin in the SDF");
    assert_eq!((m.lidar.samples, m.lidar.range_max, m.lidar.noise_stddev), (360, 3.5, 0.01));
    // Links with <inertial>: base 0.8257, LiDAR 0.114, wheels 0.1 each, caster 0.005.
    assert!(close(m.mass, 8.2573504e-01 + 0.114 + 0.1 + 0.1 + 0.005));
    assert_eq!(m.defaults_used.len(), 1);
}

// ---------------------------------------------------------------- gz-sim tags in a URDF

fn urdf_with(gazebo: &str) -> String {
    format!(
        r#"<?xml version="1.0"?>
<robot name="gzbot">
  <link name="base_link"><collision><geometry><cylinder radius="0.2" length="0.1"/></geometry></collision>
    <inertial><mass value="5"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
  <link name="wl"><collision><geometry><cylinder radius="0.04" length="0.02"/></geometry></collision></link>
  <link name="wr"><collision><geometry><cylinder radius="0.04" length="0.02"/></geometry></collision></link>
  <link name="laser"/>
  <joint name="left" type="continuous"><parent link="base_link"/><child link="wl"/><origin xyz="0 0.15 0.04" rpy="-1.5708 0 0"/></joint>
  <joint name="right" type="continuous"><parent link="base_link"/><child link="wr"/><origin xyz="0 -0.15 0.04" rpy="-1.5708 0 0"/></joint>
  <joint name="lj" type="fixed"><parent link="base_link"/><child link="laser"/><origin xyz="0.1 0 0.25" rpy="0 0 0"/></joint>
  {gazebo}
</robot>"#
    )
}

const GZ_PLUGIN: &str = r#"<gazebo><plugin filename="gz-sim-diff-drive-system" name="gz::sim::systems::DiffDrive">
  <left_joint>left</left_joint><right_joint>right</right_joint><wheel_separation>0.31</wheel_separation>
  <wheel_radius>0.045</wheel_radius><max_linear_velocity>0.7</max_linear_velocity><max_velocity>9</max_velocity>
  <max_linear_acceleration>0.8</max_linear_acceleration><topic>cmd_vel</topic></plugin></gazebo>"#;

const GZ_LIDAR: &str = r#"<gazebo reference="laser"><sensor name="l" type="gpu_lidar"><pose>0.02 0 0.05 0 0 0.1</pose>
  <update_rate>15</update_rate><lidar><scan><horizontal><samples>540</samples><resolution>1</resolution>
  <min_angle>-2.35</min_angle><max_angle>2.35</max_angle></horizontal></scan>
  <range><min>0.05</min><max>25</max><resolution>0.01</resolution></range>
  <noise><type>gaussian</type><mean>0.001</mean><stddev>0.02</stddev></noise></lidar></sensor></gazebo>"#;

#[test]
fn gz_sim_tags_inside_a_urdf() {
    let m = parse_robot(Path::new("gz.urdf"), &urdf_with(&format!("{GZ_PLUGIN}{GZ_LIDAR}"))).unwrap();
    assert!(close(m.drive.wheel_separation, 0.31) && close(m.drive.wheel_radius, 0.045));
    assert!(close(m.drive.max_wheel_speed, 0.7), "max_linear_velocity wins over max_velocity");
    assert!(close(m.drive.max_wheel_accel, 0.8));
    let l = &m.lidar;
    assert_eq!((l.samples, l.frame.as_str()), (540, "laser"));
    assert!(close(l.min_angle, -2.35) && close(l.max_angle, 2.35));
    assert!(close(l.range_min, 0.05) && close(l.range_max, 25.0) && close(l.range_resolution, 0.01));
    assert!(close(l.update_rate, 15.0) && close(l.noise_mean, 0.001) && close(l.noise_stddev, 0.02));
    assert!(close(l.pose.x, 0.12) && close(l.pose.yaw, 0.1) && close(l.height, 0.3));
    assert!(m.defaults_used.is_empty(), "{:?}", m.defaults_used);

    // max_velocity alone; a `lidar` sensor with the classic <ray> element; no update_rate.
    let plugin = GZ_PLUGIN.replace("<max_linear_velocity>0.7</max_linear_velocity>", "");
    let lidar = GZ_LIDAR
        .replace("type=\"gpu_lidar\"", "type=\"lidar\"")
        .replace("<lidar>", "<ray>")
        .replace("</lidar>", "</ray>")
        .replace("<update_rate>15</update_rate>", "");
    let m = parse_robot(Path::new("gz.urdf"), &urdf_with(&format!("{plugin}{lidar}"))).unwrap();
    assert!(close(m.drive.max_wheel_speed, 9.0));
    assert_eq!(m.lidar.samples, 540);
    assert_eq!(m.defaults_used, vec!["lidar update_rate=10.0 Hz (no <update_rate> in the sensor)"]);

    // No limits anywhere: both defaults are listed, with the gz-sim names.
    let plugin = GZ_PLUGIN
        .replace("<max_linear_velocity>0.7</max_linear_velocity><max_velocity>9</max_velocity>", "")
        .replace("<max_linear_acceleration>0.8</max_linear_acceleration>", "");
    let m = parse_robot(Path::new("gz.urdf"), &urdf_with(&format!("{plugin}{GZ_LIDAR}"))).unwrap();
    assert_eq!(m.defaults_used.len(), 2);
    assert!(
        m.defaults_used[1].starts_with("max_wheel_accel=1.0 m/s² (no <max_linear_acceleration>"),
        "{:?}",
        m.defaults_used
    );

    // Bad values name the plugin and the field.
    let bad = GZ_PLUGIN.replace("<wheel_radius>0.045</wheel_radius>", "<wheel_radius>-1</wheel_radius>");
    let e = parse_robot(Path::new("gz.urdf"), &urdf_with(&format!("{bad}{GZ_LIDAR}"))).unwrap_err().to_string();
    assert_eq!(e, "gz.urdf: gazebo/plugin[gz-sim-diff-drive-system]/wheel_radius: must be positive, got -1");
    let bad = GZ_LIDAR.replace("<samples>540</samples>", "");
    let e = parse_robot(Path::new("gz.urdf"), &urdf_with(&format!("{GZ_PLUGIN}{bad}"))).unwrap_err().to_string();
    assert_eq!(e, "gz.urdf: gazebo[reference=laser]/sensor/lidar/scan/horizontal/samples: missing");
}

// ---------------------------------------------------------------- SDF models

/// A model whose frames use `relative_to` (a link, a joint, a frame) and degrees.
fn sdf_model(base_geometry: &str, extra: &str) -> String {
    format!(
        r#"<?xml version="1.0"?>
<sdf version="1.9"><model name="rover">
  <frame name="mount"><pose relative_to="base_link">0.1 0 0.3 0 0 0</pose></frame>
  <link name="base_link"><pose>0 0 0.05 0 0 0</pose>
    <inertial><mass>12</mass></inertial>
    <collision name="body"><pose>0.05 0.01 0.1 0 0 90</pose><geometry>{base_geometry}</geometry></collision></link>
  <link name="lw"><pose relative_to="left">0 0 0 0 0 0</pose><inertial/>
    <collision name="c"><geometry><cylinder><radius>0.06</radius><length>0.03</length></cylinder></geometry></collision></link>
  <link name="rw"><pose>0 -0.2 0.06 -1.5708 0 0</pose>
    <collision name="c"><geometry><cylinder><radius>0.06</radius><length>0.03</length></cylinder></geometry></collision></link>
  <link name="scanner"><pose relative_to="mount">0 0 0 0 0 0</pose>
    <sensor name="front" type="gpu_lidar"><pose degrees="true">0.05 0 0.02 0 0 90</pose><update_rate>8</update_rate>
      <lidar><scan><horizontal><samples>100</samples><min_angle>-1</min_angle><max_angle>1</max_angle></horizontal></scan>
      <range><min>0.1</min><max>12</max></range></lidar></sensor></link>
  <joint name="left" type="revolute"><pose relative_to="base_link">0 0.2 0.01 -1.5708 0 0</pose><parent>base_link</parent><child>lw</child>
    <axis><xyz>0 0 1</xyz><limit><velocity>10</velocity></limit></axis></joint>
  <joint name="right" type="revolute"><parent>base_link</parent><child>rw</child>
    <axis><xyz>0 0 1</xyz><limit><velocity>12</velocity></limit></axis></joint>
  <plugin filename="gz-sim-diff-drive-system" name="gz::sim::systems::DiffDrive">
    <left_joint>left</left_joint><right_joint>right</right_joint></plugin>
  {extra}
</model></sdf>"#
    )
}

const BOX: &str = "<box><size>0.5 0.4 0.2</size></box>";

#[test]
fn sdf_only_robot_with_composed_frames() {
    let m = parse_sdf_robot(Path::new("rover.sdf"), &sdf_model(BOX, "")).unwrap();
    assert_eq!(m.name, "rover");
    match m.footprint {
        Footprint::Rect { offset, size_x, size_y } => {
            assert!(close(size_x, 0.5) && close(size_y, 0.4));
            // The collision pose is in radians unless degrees="true": 90 rad of yaw.
            assert!(close(offset.x, 0.05) && close(offset.y, 0.01));
            let want = 90f64.sin().atan2(90f64.cos());
            assert!((offset.yaw - want).abs() < 1e-9, "{} vs {want}", offset.yaw);
        }
        other => panic!("{other:?}"),
    }
    assert!(close(m.mass, 12.0 + 1.0), "an <inertial> without <mass> is SDF's 1 kg; a link without none");
    // Wheel joints at y = +0.2 (relative to base_link) and -0.2 (in the child link rw).
    assert!(close(m.drive.wheel_separation, 0.4));
    assert!(close(m.drive.wheel_radius, 0.06));
    assert!(close(m.drive.max_wheel_speed, 10.0 * 0.06), "the smaller joint limit × radius");
    assert_eq!(
        m.defaults_used,
        vec!["max_wheel_accel=1.0 m/s² (no <max_linear_acceleration> in the diff-drive plugin)"]
    );
    // LiDAR: mount frame (0.1, 0, 0.3 from base_link), then the sensor 0.05 ahead, turned 90°.
    let l = &m.lidar;
    assert_eq!(l.frame, "scanner");
    assert!(close(l.pose.x, 0.15) && close(l.pose.y, 0.0), "{:?}", l.pose);
    assert!((l.pose.yaw - std::f64::consts::FRAC_PI_2).abs() < 1e-9);
    assert!(close(l.height, 0.32));
    assert!(close(l.update_rate, 8.0) && l.samples == 100);

    // A cylinder or a sphere footprint; the classic gazebo_ros plugin in a model.
    let m = parse_sdf_robot(
        Path::new("rover.sdf"),
        &sdf_model("<sphere><radius>0.3</radius></sphere>", "").replace(
            "<plugin filename=\"gz-sim-diff-drive-system\" name=\"gz::sim::systems::DiffDrive\">",
            "<plugin filename=\"libgazebo_ros_diff_drive.so\" name=\"d\"><wheel_diameter>0.1</wheel_diameter><max_wheel_acceleration>2</max_wheel_acceleration>",
        ),
    )
    .unwrap();
    assert!(matches!(m.footprint, Footprint::Circle { radius, .. } if close(radius, 0.3)));
    assert!(close(m.drive.wheel_radius, 0.05) && close(m.drive.max_wheel_accel, 2.0));
    assert!(m.defaults_used.is_empty());
}

#[test]
fn sdf_errors_name_the_file_and_the_element() {
    let err = |text: String| parse_sdf_robot(Path::new("rover.sdf"), &text).unwrap_err().to_string();
    let e = err(sdf_model("<mesh><uri>model://rover/body.stl</uri></mesh>", ""));
    assert!(e.starts_with("rover.sdf: model[rover]/link[base_link]/collision[body]/geometry: a <mesh>"), "{e}");
    let e = err(sdf_model(BOX, "").replace("relative_to=\"mount\"", "relative_to=\"nowhere\""));
    assert!(e.contains("relative_to=\"nowhere\"") && e.contains("no link, joint or frame named \"nowhere\""), "{e}");
    let e = err(sdf_model(BOX, "").replace(
        "<frame name=\"mount\"><pose relative_to=\"base_link\">",
        "<frame name=\"mount\"><pose relative_to=\"scanner\">",
    ));
    assert!(e.contains("cycle") && e.len() < 300, "{e}");
    let e = err(sdf_model(BOX, "").replace("<left_joint>left</left_joint>", "<left_joint>wheel_l</left_joint>"));
    assert!(e.contains("plugin[gz-sim-diff-drive-system]/left_joint: no joint named \"wheel_l\""), "{e}");
    let e = err(sdf_model(BOX, "")
        .replace("gz-sim-diff-drive-system", "gz-sim-joint-state-publisher-system")
        .replace("gz::sim::systems::DiffDrive", "jsp"));
    assert!(e.contains("no diff-drive <plugin>"), "{e}");
    let e = err(sdf_model(BOX, "").replace("0.05 0 0.02 0 0 90", "0.05 0 0.02 90 0 0"));
    assert!(e.contains("tilts the scan plane by 90°"), "{e}");
    let e = err(sdf_model(BOX, "").replace("type=\"gpu_lidar\"", "type=\"camera\""));
    assert!(e.contains("no LiDAR <sensor"), "{e}");
    let e = err("<sdf version=\"1.9\"><world name=\"w\"/></sdf>".into());
    assert!(e.contains("found <world>"), "{e}");
    let e = err("<robot name=\"x\"/>".into());
    assert!(e.contains("expected <sdf>"), "{e}");
    let e = err(sdf_model(BOX, "").replace("<pose>0 -0.2 0.06 -1.5708 0 0</pose>", "<pose>0 -0.2 zero</pose>"));
    assert!(e.contains("model[rover]/link[rw]/pose: expected numbers"), "{e}");
}

// ---------------------------------------------------------------- scenarios

#[test]
fn office_turtlebot3_loads_with_the_datasheet_speed() {
    let l = Scenario::load_all(&root().join("scenarios/office_turtlebot3.toml")).unwrap();
    assert_eq!(l.models.len(), 3);
    for (r, m) in l.scenario.robots.iter().zip(&l.models) {
        assert!(matches!(&r.description, RobotDescription::Urdf { gazebo_model: Some(_), .. }));
        assert!(close(m.drive.max_wheel_speed, 0.22));
        assert!(m.defaults_used.is_empty(), "{:?}", m.defaults_used);
        assert_eq!(m.overrides, vec!["max_wheel_speed=0.22 m/s"]);
        assert_eq!(
            m.provenance_line(&r.name),
            format!(
                "{} (turtlebot3_burger): defaults used: none · set by the scenario: max_wheel_speed=0.22 m/s",
                r.name
            )
        );
        let cfg = l.scenario.lidar_config(m);
        assert_eq!((cfg.samples, cfg.rate_hz, cfg.range_max), (360, 5.0, 3.5));
    }
}

/// A scenario in a fresh folder beside copies of the office and the Burger.
fn scenario_with(name: &str, robots: &str) -> Result<orion_sim::scenario::LoadedScenario, String> {
    let d = tmp(name);
    std::fs::copy(root().join("worlds/office_30x10.toml"), d.join("office.toml")).unwrap();
    for f in ["turtlebot3_burger.urdf", "turtlebot3_burger.model.sdf"] {
        std::fs::copy(burger_dir().join(f), d.join(f)).unwrap();
    }
    let p = d.join("s.toml");
    std::fs::write(
        &p,
        format!("world = \"office.toml\"\nseed = 1\ntime_limit = 60.0\n[planner]\nname = \"greedy\"\n{robots}"),
    )
    .unwrap();
    Scenario::load_all(&p).map_err(|e| e.message)
}

#[test]
fn scenario_overrides_defaults_and_description_kinds() {
    let both = "urdf = \"turtlebot3_burger.urdf\"\ngazebo_model = \"turtlebot3_burger.model.sdf\"\n";
    let l = scenario_with(
        "kinds",
        &format!(
            "[[robots]]\n{both}start = [1.5, 4.0, 0.0]\n\
             [[robots]]\nsdf = \"turtlebot3_burger.model.sdf\"\nstart = [1.5, 5.0, 0.0]\nmax_wheel_speed = 0.22\nmax_wheel_accel = 0.5\nmass = 1.5\n\
             [[robots]]\n{both}start = [1.5, 6.0, 0.0]\nwheel_separation = 0.17\nwheel_radius = 0.034\n"
        ),
    )
    .unwrap();
    let [a, b, c] = [&l.models[0], &l.models[1], &l.models[2]];
    assert!(close(a.drive.max_wheel_speed, 1.0));
    assert_eq!(a.defaults_used.len(), 1);
    assert!(a
        .provenance_line("robot_0")
        .starts_with("robot_0 (turtlebot3_burger): defaults used: max_wheel_speed=1.0 m/s"));
    assert!(matches!(&l.scenario.robots[1].description, RobotDescription::Sdf { .. }));
    assert!(close(b.drive.max_wheel_speed, 0.22) && close(b.drive.max_wheel_accel, 0.5) && close(b.mass, 1.5));
    assert!(b.defaults_used.is_empty());
    assert_eq!(b.overrides, vec!["max_wheel_speed=0.22 m/s", "max_wheel_accel=0.5 m/s²", "mass=1.5 kg"]);
    assert!(close(c.drive.wheel_separation, 0.17) && close(c.drive.wheel_radius, 0.034));
    assert_eq!(c.defaults_used, a.defaults_used, "overriding other fields keeps the speed default");

    for (robots, needle) in [
        (
            "urdf = \"turtlebot3_burger.urdf\"\nsdf = \"turtlebot3_burger.model.sdf\"\n",
            "robots[0]: give urdf or sdf, not both",
        ),
        (
            "sdf = \"turtlebot3_burger.model.sdf\"\ngazebo_model = \"turtlebot3_burger.model.sdf\"\n",
            "robots[0].gazebo_model: goes with urdf",
        ),
        ("", "robots[0]: needs a description"),
        (&format!("{both}max_wheel_speed = -0.2\n"), "robots[0].max_wheel_speed: must be a positive number, got -0.2"),
        (
            "urdf = \"turtlebot3_burger.urdf\"\ngazebo_model = \"missing.sdf\"\n",
            "robots[0].gazebo_model: file not found",
        ),
        ("urdf = \"turtlebot3_burger.urdf\"\n", "the LiDAR is required"),
        (&format!("{both}max_speed = 1.0\n"), "max_speed"),
    ] {
        let e = scenario_with("bad", &format!("[[robots]]\n{robots}start = [1.5, 5.0, 0.0]\n")).unwrap_err();
        assert!(e.contains(needle), "`{needle}` missing in {e}");
    }
}

#[test]
fn the_existing_robots_keep_their_models() {
    let amr = load_robot(&root().join("robots/amr.urdf")).unwrap();
    assert!(amr.defaults_used.is_empty() && amr.overrides.is_empty() && amr.gazebo_model.is_none());
    let indoor = load_robot(&root().join("robots/indoor.urdf")).unwrap();
    assert!(indoor.defaults_used.is_empty(), "{:?}", indoor.defaults_used);
    // Through a scenario the same model comes back (no overrides).
    let l = Scenario::load_all(&root().join("scenarios/office_rehearsal.toml")).unwrap();
    let mut through = l.models[0].clone();
    assert!(through.source.ends_with("robots/indoor.urdf"));
    through.source = indoor.source.clone();
    assert_eq!(through, indoor);
}

#[test]
fn office_turtlebot3_runs_to_arrival_without_contacts() {
    let d = tmp("run");
    let json = d.join("run.json");
    let out = Command::new(env!("CARGO_BIN_EXE_orion-sim"))
        .current_dir(root())
        .args(["run", "scenarios/office_turtlebot3.toml", "--time-limit", "400", "--json"])
        .arg(&json)
        .output()
        .unwrap();
    let (stdout, stderr) = (String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "{stdout}{stderr}");
    assert_eq!(
        stderr.lines().filter(|l| l.contains("(turtlebot3_burger): defaults used: none")).count(),
        3,
        "{stderr}"
    );
    let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(r["success"], true, "{stdout}");
    for robot in r["robots"].as_array().unwrap() {
        assert_eq!(robot["shelf_contacts"], 0, "{stdout}");
        assert_eq!(robot["robot_contacts"], 0, "{stdout}");
    }
    assert!(r["makespan"].as_f64().unwrap() < 400.0);
    let e = Command::new(env!("CARGO_BIN_EXE_orion-sim"))
        .current_dir(root())
        .args(["run", "scenarios/office_turtlebot3.toml", "--time-limit", "0"])
        .output()
        .unwrap();
    assert_eq!(e.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&e.stderr).contains("--time-limit: must be a positive number"));
}
