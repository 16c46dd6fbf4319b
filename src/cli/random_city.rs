//! `skylane random-city`: a seeded random city written as a world file (or to standard output).

use super::RandomCityArgs;

pub fn run(args: &RandomCityArgs) -> anyhow::Result<()> {
    let spec = crate::world::RandomCity::with_density(args.buildings as usize);
    let world = crate::world::random_city(args.seed, &spec);
    let text = format!(
        "# Random city: seed {}, {} buildings in {:.0} m x {:.0} m (skylane random-city)\n{}",
        args.seed,
        world.obstacles.len(),
        spec.extent,
        spec.extent,
        world.to_yaml()
    );
    match &args.out {
        Some(path) => std::fs::write(path, text)
            .map_err(|e| anyhow::anyhow!("cannot write '{}': {e}", path.display()))?,
        None => print!("{text}"),
    }
    Ok(())
}
