use orion_sim::episode::{ConflictRules, EpisodeConfig, GraphEpisode};
use orion_sim::map::load_orion_pair;
use orion_sim::planner::planner_by_name;
fn main() {
    let m: usize = std::env::args().nth(1).unwrap().parse().unwrap();
    let k: usize = std::env::args().nth(2).unwrap().parse().unwrap();
    let a: usize = std::env::args().nth(3).unwrap().parse().unwrap();
    let base = "../shared/data/orion-maps";
    let p = load_orion_pair(
        format!("{base}/maps_priori_test_new_3/img_{m}.png").as_ref(),
        format!("{base}/maps_GT_test_new_3/img_{m}.png").as_ref(),
        3,
    )
    .unwrap();
    let w = std::path::Path::new("../shared/fixtures/orion-reference/policy_random_seed1155.safetensors");
    let mut planner = planner_by_name("orion", Some(w)).unwrap();
    let cfg = EpisodeConfig { conflicts: ConflictRules::reference(), ..Default::default() };
    let mut ep = GraphEpisode::new(&p, 3, cfg).unwrap();
    for _ in 0..k {
        ep.step(planner.as_mut()).unwrap();
    }
    let b = ep.observe(a);
    println!("navi {:?}\nexplore {:?}", b.navi_path, b.explore_path);
    ep.step(planner.as_mut()).unwrap();
    println!("logit {:?}", ep.records[k].termination_logit[a]);
}
