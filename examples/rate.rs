use avplug::scene::*;
fn main() {
    let env = Environment::new(EnvironmentKind::Tabletop);
    for tier in 1..=3 { let set = ObjectSet::tier(tier).unwrap(); let _ = sample_scene(&env, &set, 999, &SamplerOptions::default()); }
    for tier in 1..=3 {
        let set = ObjectSet::tier(tier).unwrap();
        let mut times = vec![];
        for seed in 0..200 { let t = std::time::Instant::now(); sample_scene(&env, &set, seed, &SamplerOptions::default()).unwrap(); times.push(t.elapsed().as_secs_f64()*1e3); }
        let mean = times.iter().sum::<f64>()/200.0;
        times.sort_by(f64::total_cmp);
        println!("tier {tier}: mean {mean:.1} ms, median {:.1}, p90 {:.1}, max {:.1}", times[100], times[180], times[199]);
    }
}
