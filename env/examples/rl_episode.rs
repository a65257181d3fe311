//! One episode of `Maglev-v0`'s environment, stepped from Rust without Python: constant
//! actions (the middle of the gain ranges), then the return and the final `info`.
//!
//! `cargo run --release -p maglev-env --example rl_episode`

use maglev_env::rl::{status_names, Env, EnvOptions, EpisodeStart, Stat, STATS};

fn main() -> Result<(), maglev_env::rl::Error> {
    let env = Env::new(EnvOptions::default())?;
    let spec = env.spec();
    // Each draw (speed, a_rst, av_scale) at the low end of its range.
    let start = EpisodeStart {
        seed: 0,
        draws: std::array::from_fn(|i| spec.draws[i].range.0),
    };
    let mut episode = env.initial();
    env.reset(&mut episode, start)?;
    let action = vec![0.0f32; spec.act_dim];
    let mut obs = vec![0.0f32; spec.observation.len()];
    let mut ret = 0.0;
    loop {
        let step = env.step(&mut episode, &action)?;
        env.observation(&episode, &mut obs);
        ret += step.reward;
        if step.terminated {
            break;
        }
    }
    let mut stats = [0.0; STATS];
    env.stats(&episode, &mut stats);
    println!(
        "Maglev-v0, preset {}, {} km/h",
        env.options().preset,
        start.value(&maglev_env::rl::SPEED_KMH)
    );
    println!("steps {}, return {ret:.6}", episode.steps());
    println!("final info:");
    for stat in Stat::ALL {
        let v = stats[stat.index()];
        match stat {
            Stat::Status => println!("  {:<18} {}", stat.name(), status_names()[v as usize]),
            _ => println!("  {:<18} {v}", stat.name()),
        }
    }
    Ok(())
}
