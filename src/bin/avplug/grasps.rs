//! `avplug grasps MESH` and `avplug quality-map MESH`: grasp sets and the
//! expected grasp quality map from the command line.

use std::path::PathBuf;

use anyhow::Result;
use avplug::grasp::compare::share;
use avplug::grasp::{
    compare_models, suctionnet_scored, GraspSet, GraspSetParams, QualityMap, ScoreStats, SuctionCup, SuctionGrasp,
    SuctionModel, WeightedPose,
};
use avplug::plot::grasps::{write_grasp_set_figure, write_quality_map_figure};
use avplug::scene::ObjectModel;

use crate::stable_poses::{load_object, MeshObjectArgs};

/// Where and how a grasp set is computed (shared by both commands).
#[derive(clap::Args)]
pub struct SetArgs {
    /// A mesh file (.obj, .stl, .ply, .gltf, .glb; metres unless --scale; uniform density,
    /// see --density) or a built-in object name (lightbulb, cfl, flashlight,
    /// spray_bottle, fire_extinguisher).
    mesh: String,
    #[command(flatten)]
    object: MeshObjectArgs,
    /// Number of grasps sampled over the surface (default: the experiments' set size).
    #[arg(long, default_value_t = avplug::grasp::GraspSetParams::default().count)]
    count: usize,
    /// Seed of the sampling and the perturbations.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Cache directory of grasp sets (keyed by mesh, parameters and the
    /// grasp model's version); without it this command computes the set and
    /// reads or writes no cache (the commands that run the planner use
    /// `$AVPLUG_CACHE`, else `$XDG_CACHE_HOME/avplug`, else `~/.cache/avplug`).
    #[arg(long)]
    cache: Option<PathBuf>,
}

/// The quality model `avplug grasps` scores the grasps with.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum QualityModel {
    /// Dex-Net 3.0's spring model with perturbations (the robust quality
    /// the planner and the experiments use).
    Dexnet,
    /// SuctionNet-1Billion's seal score (fit × deform of a 1 cm ring, no
    /// perturbations) at the same contacts, axis against the approach.
    Suctionnet,
}

/// Arguments of `avplug grasps`.
#[derive(clap::Args)]
pub struct GraspsArgs {
    #[command(flatten)]
    set: SetArgs,
    /// The quality model the statistics, JSON and picture show.
    #[arg(long, value_enum, default_value_t = QualityModel::Dexnet)]
    model: QualityModel,
    /// Score the set with both models and print each one's statistics and
    /// the Spearman rank correlation between them.
    #[arg(long, conflicts_with_all = ["model", "png"])]
    compare_models: bool,
    /// Print JSON instead of text: the grasps (each with contact, approach,
    /// quality; with --model suctionnet also its seal score's parts), or
    /// with --compare-models the comparison.
    #[arg(long)]
    json: bool,
    /// Write a picture of the grasps on the mesh (two views with the mesh's
    /// axes, contacts coloured red = 0 to green = 1 by quality, with its scale).
    #[arg(long)]
    png: Option<PathBuf>,
}

/// Arguments of `avplug quality-map`.
#[derive(clap::Args)]
pub struct QualityMapArgs {
    #[command(flatten)]
    set: SetArgs,
    /// Write the map as a PNG heat map (azimuth and polar axes, colour scale).
    #[arg(long)]
    png: Option<PathBuf>,
    /// Pixels per 5 deg bin in the PNG.
    #[arg(long, default_value_t = 8)]
    cell_px: u32,
    /// Score each direction by the grasps within this angle of it, degrees
    /// (the planner's psi; 0: only the grasps in its own 5 deg bin).
    #[arg(long, default_value_t = avplug::planner::PlannerConfig::default().psi_deg)]
    psi: f64,
}

fn grasp_set(args: &SetArgs) -> Result<(ObjectModel, SuctionModel, GraspSet)> {
    let object = load_object(&args.mesh, &args.object)?;
    let model = SuctionModel::new(object.rigid_body()?, SuctionCup::default())?;
    let params = GraspSetParams { count: args.count, seed: args.seed, ..GraspSetParams::default() };
    let set = match &args.cache {
        Some(dir) => {
            let (set, outcome) = GraspSet::load_or_compute(&model, &params, dir)?;
            tracing::info!("grasp set {}: {outcome:?}", set.key);
            set
        }
        None => GraspSet::compute(&model, &params)?,
    };
    Ok((object, model, set))
}

pub fn run_grasps(args: GraspsArgs) -> Result<()> {
    let (object, dexnet_model, set) = grasp_set(&args.set)?;
    if args.compare_models {
        let comparison = compare_models(&object.name, &object.rigid_body()?, &dexnet_model, &set)?;
        if args.json {
            println!("{}", serde_json::to_string_pretty(&comparison)?);
        } else {
            print_object(&object);
            println!("grasps      {}", comparison.grasps);
            let rho =
                |r: Option<f64>| r.map_or("undefined (a model scores every grasp alike)".into(), |r| format!("{r:.3}"));
            println!("spearman    {} (dexnet quality vs suctionnet)", rho(comparison.spearman_rho));
            println!(
                "            {} (dexnet seal rate, no wrench test, vs suctionnet)",
                rho(comparison.spearman_rho_seal)
            );
            println!("{:<12}{:>9} {:>11} {:>11}", "", "dexnet", "dexnet seal", "suctionnet");
            let models = [&comparison.dexnet, &comparison.dexnet_seal_rate, &comparison.suctionnet];
            let row = |label: &str, cell: &dyn Fn(&ScoreStats) -> String| {
                println!("{label:<12}{:>9} {:>11} {:>11}", cell(models[0]), cell(models[1]), cell(models[2]));
            };
            let percent = |v: f64| format!("{:.1} %", 100.0 * v);
            row("mean q", &|s| format!("{:.3}", s.mean));
            row("q >= 0.75", &|s| percent(s.share_at_least_075));
            row("q >= 0.8", &|s| percent(s.share_at_least_08));
            row("q = 0", &|s| percent(s.share_zero));
            println!(
                "collision   {:.1} % (suctionnet, not in its score)",
                100.0 * comparison.suctionnet_collision_share
            );
        }
        return Ok(());
    }
    // The grasps as the chosen model scores them.
    let scored = match args.model {
        QualityModel::Dexnet => None,
        QualityModel::Suctionnet => Some(suctionnet_scored(&object.rigid_body()?, &set)?),
    };
    let grasps: Vec<SuctionGrasp> = match &scored {
        None => set.grasps.clone(),
        Some(scored) => scored.iter().map(|s| s.grasp).collect(),
    };
    if let Some(path) = &args.png {
        let model = match args.model {
            QualityModel::Dexnet => "Dex-Net 3.0 quality",
            QualityModel::Suctionnet => "SuctionNet seal score",
        };
        let title = format!("{}: {} grasps, contacts coloured by {model}", object.name, grasps.len());
        write_grasp_set_figure(&object, &grasps, &title, path)?;
    }
    if args.json {
        match &scored {
            None => println!("{}", serde_json::to_string_pretty(&grasps)?),
            Some(scored) => println!("{}", serde_json::to_string_pretty(scored)?),
        }
        return Ok(());
    }
    print_object(&object);
    let qualities: Vec<f64> = grasps.iter().map(|g| g.quality).collect();
    let stats = ScoreStats::of(&qualities);
    println!(
        "model       {}",
        match args.model {
            QualityModel::Dexnet => "dexnet (Dex-Net 3.0 robust quality)",
            QualityModel::Suctionnet => "suctionnet (SuctionNet-1Billion seal score)",
        }
    );
    println!("grasps      {}", grasps.len());
    println!("mean q      {:.3}", stats.mean);
    println!("q >= 0.75   {:.1} %", 100.0 * stats.share_at_least_075);
    println!("q >= 0.8    {:.1} %", 100.0 * stats.share_at_least_08);
    println!("q = 0       {:.1} %", 100.0 * stats.share_zero);
    if let Some(scored) = &scored {
        let empty = scored.iter().filter(|s| s.seal.empty_bin.is_some()).count();
        println!("empty bin   {:.1} % (ring off the surface)", 100.0 * share(empty, scored.len()));
        let collisions = scored.iter().filter(|s| s.seal.collision).count();
        println!("collision   {:.1} % (not in the score)", 100.0 * share(collisions, scored.len()));
    }
    println!("quality histogram:");
    let hist = GraspSet { grasps, ..set }.quality_histogram(10);
    let top = hist.iter().copied().max().unwrap_or(0).max(1);
    for (i, n) in hist.iter().enumerate() {
        let bar = "#".repeat((n * 50).div_ceil(top));
        println!(
            "  [{:.1}, {:.1}{} {:>6}  {bar}",
            i as f64 / 10.0,
            (i + 1) as f64 / 10.0,
            if i == 9 { "]" } else { ")" },
            n
        );
    }
    Ok(())
}

fn print_object(object: &ObjectModel) {
    let size = object.size();
    println!(
        "object      {} ({:.0} x {:.0} x {:.0} mm, {:.0} g)",
        object.name,
        size.x * 1e3,
        size.y * 1e3,
        size.z * 1e3,
        object.mass.mass * 1e3
    );
    println!(
        "mass        {:.1} g of {} at {:.0} kg/m^3 ({} bodies)",
        object.mass.mass * 1e3,
        object.solid.describe(),
        object.density(),
        object.bodies
    );
}

pub fn run_quality_map(args: QualityMapArgs) -> Result<()> {
    let (object, _, set) = grasp_set(&args.set)?;
    let poses: Vec<WeightedPose> =
        object.stable_poses()?.iter().map(|p| WeightedPose { probability: p.probability, pose: p.transform }).collect();
    let map = QualityMap::compute_within(&set, &poses, args.psi)?;
    if let Some(path) = &args.png {
        let title = format!("{}: expected grasp quality over approach directions (psi {} deg)", object.name, args.psi);
        write_quality_map_figure(&map, &title, args.cell_px, path)?;
    }
    println!("{}", serde_json::to_string(&map)?);
    Ok(())
}
