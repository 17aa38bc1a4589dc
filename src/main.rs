use ooi::{envs::*, option_sets, Environment, Learner, LearnerConfig, Rng};
use rand::SeedableRng;
fn main() {
    let which = std::env::args().nth(1).unwrap_or("treemaze-14".into());
    let oois = std::env::args().nth(2).map(|s| s == "1").unwrap_or(true);
    let c = TreeMazeConfig::default();
    let mut env = TreeMaze::new(c);
    let mut set = option_sets::treemaze::by_name(&which, &c).unwrap();
    if !oois { set = set.without_oois(); }
    let mut rng = Rng::seed_from_u64(std::env::args().nth(3).map(|s| s.parse().unwrap()).unwrap_or(1));
    let mut l = Learner::new(set, env.n_features(), LearnerConfig::default(), &mut rng);
    let t = std::time::Instant::now();
    let mut acc = 0.0; let mut len = 0;
    for e in 0..20000 {
        let ep = l.run_episode(&mut env, &mut rng).unwrap();
        acc += ep.ret; len += ep.length;
        if (e + 1) % 2000 == 0 { println!("{e} {:.3} len {:.1} {:?}", acc / 2000.0, len as f32 / 2000.0, l.last_update()); acc = 0.0; len = 0; }
    }
    println!("{:.0} eps/s", 20000.0 / t.elapsed().as_secs_f64());
}
