use orion_sim::episode::{EpisodeConfig, GraphEpisode};
use orion_sim::graph::{dijkstra, node_coords};
use orion_sim::map::load_orion_pair;
use orion_sim::planner::GreedyPlanner;
fn main() {
    let m = std::env::args().nth(1).unwrap_or("img_1".into());
    let p = load_orion_pair(
        &format!("../shared/data/orion-maps/maps_priori_test_new_3/{m}.png").as_ref(),
        &format!("../shared/data/orion-maps/maps_GT_test_new_3/{m}.png").as_ref(),
        3,
    )
    .unwrap();
    let mut ep = GraphEpisode::new(&p, 3, EpisodeConfig::default()).unwrap();
    let r = ep.run(&mut GreedyPlanner).unwrap();
    println!("success {}", r.success);
    let order = ep.belief.combined.ordered();
    for a in 0..3 {
        let t = ep.belief.targets[a];
        let d = dijkstra(&order, ep.positions[a], |k| ep.belief.combined.neighbors(k));
        println!(
            "agent {a} at {:?} target {:?} in graph {} dist {} done {}",
            node_coords(ep.positions[a]),
            node_coords(t),
            ep.belief.combined.contains(t),
            d.dist_to(t),
            ep.done[a]
        );
        let reach = order.iter().filter(|k| d.dist_to(**k) < 1e8).count();
        println!("  reachable nodes {reach} of {}", order.len());
    }
}
