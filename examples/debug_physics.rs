use orion_sim::episode::PhysicsEpisode;
use orion_sim::planner::GreedyPlanner;
use orion_sim::scenario::Scenario;
fn main() {
    let l = Scenario::load_all(std::path::Path::new("scenarios/warehouse_3robots.toml")).unwrap();
    println!("shelves {}", l.world.shelves.len());
    let mut ep = PhysicsEpisode::new(l).unwrap();
    let mut p = GreedyPlanner;
    let mut k = 0;
    while !ep.is_finished() && ep.sim.time() < 16.0 {
        ep.step(&mut p).unwrap();
        k += 1;
        if k % 50 == 0 {
            for i in [1usize, 2] {
                let q = ep.sim.pose(ep.handles[i]);
                let c = ep.sim.contact_stats(ep.handles[i]);
                print!(
                    "t={:.0} r{i} ({:.1},{:.1},{:.2}) wp {:?} node {:?} c{} | ",
                    ep.sim.time(),
                    q.x,
                    q.y,
                    q.yaw,
                    ep.waypoints[i],
                    ep.nodes[i],
                    c.static_contacts
                );
            }
            println!();
        }
    }
}
