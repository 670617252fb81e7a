//! Deploy a design from Rust: load it, mesh it, solve for the stable equilibrium with progress,
//! and write the deployed shape (OBJ, with the rods as solids) and its preview numbers.
//!
//!     cargo run --release --example deploy -- designs/square-frame.json build/deployed_rs.obj

use kps::solve::newton::NewtonSettings;
use kps::Scene;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let design_path = args
        .next()
        .unwrap_or_else(|| "designs/square-frame.json".into());
    let out = args.next().unwrap_or_else(|| "deployed_rs.obj".into());
    let design = kps::design::from_json(&std::fs::read_to_string(&design_path)?)?;
    let mut scene = Scene::new(&design)?;
    println!(
        "{design_path}: {} vertices, {} parameters",
        scene.layout.len(),
        design.parameter_count()
    );
    let mut shown = -1i32;
    let (report, result) = scene.solve_phased(&NewtonSettings::default(), &mut |p| {
        let tenth = (10.0 * p.fraction) as i32;
        if tenth > shown {
            shown = tenth;
            println!(
                "  {:3.0} % (iteration {}, residual {:.2e})",
                100.0 * p.fraction,
                p.iteration,
                p.residual
            );
        }
        false // true would cancel
    });
    result?;
    println!(
        "stable {} after {} iterations, {:.2} s, energy {:.4} N mm",
        report.stable, report.iterations, report.seconds, report.energy
    );
    let x = scene.reported_positions();
    let height = x.iter().map(|p| p[2]).fold(f64::MIN, f64::max)
        - x.iter().map(|p| p[2]).fold(f64::MAX, f64::min);
    println!("height {height:.2} mm");
    std::fs::write(&out, kps::export::mesh_files::obj_with_solids(&scene))?;
    println!("wrote {out}");
    Ok(())
}
