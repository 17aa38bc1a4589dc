use ooi::action::ContinuousEnvironment;
use ooi::envs::{KheperaActions, KheperaConfig, KheperaContinuous};
use ooi::option_sets::khepera_continuous::{self as kc, DriveTo};
use ooi::options::parametric::ContinuousController;
use ooi::{Observation, Rng};
use rand::SeedableRng;
fn main() {
    for speed in [0.1f32, 0.2, 0.25, 0.3, 0.35, 0.4, 0.5] {
        let config = KheperaConfig { actions: KheperaActions::Continuous, ..Default::default() };
        let mut env = KheperaContinuous::new(config);
        let (_, mu) = kc::expert("khepera-continuous-12").unwrap();
        let mut lens = [vec![], vec![], vec![]];
        let mut colls = [0usize; 3];
        for seed in 0..10 {
            let mut rng = Rng::seed_from_u64(seed);
            let mut obs = Observation { features: vec![0.0; 21], index: None };
            env.reset(&mut rng, &mut obs);
            let (mut previous, mut running) = (None, None);
            let mut action = [0.0; 2];
            let mut t0 = 0;
            for t in 0..5000 {
                let j = *running.get_or_insert_with(|| mu.choose(obs.index, previous).unwrap());
                let d = DriveTo { colour: j / 4 };
                d.act(&obs.features, &[speed], &mut action);
                for a in action.iter_mut() {
                    *a = a.clamp(-0.5, 0.5);
                }
                let end = d.ends(&obs.features, &[speed]);
                let s = env.step(&action, &mut rng, &mut obs).unwrap();
                if env.world().collided() {
                    colls[j / 4] += 1;
                    if std::env::var("V").is_ok() && colls[j / 4] % 500 == 1 {
                        let p = ooi::scene::Scene::pose(&env);
                        println!(
                            "stuck opt {j} speed {speed} ({:.3},{:.3},{:.3}) wheels {:?} action {:?} f {:?}",
                            p.x,
                            p.y,
                            p.heading,
                            env.wheels(),
                            action,
                            &obs.features
                        );
                    }
                }
                if end {
                    lens[j / 4].push(t - t0);
                    previous = running.take();
                    t0 = t;
                }
                if s.done() {
                    break;
                }
            }
        }
        let stat = |v: &mut Vec<usize>| {
            v.sort();
            if v.is_empty() {
                return String::from("-");
            }
            format!("n{} med {} p90 {} max {}", v.len(), v[v.len() / 2], v[v.len() * 9 / 10], v[v.len() - 1])
        };
        println!(
            "speed {speed}: R {} | G {} | B {} | collisions {:?}",
            stat(&mut lens[0]),
            stat(&mut lens[1]),
            stat(&mut lens[2]),
            colls
        );
    }
}
