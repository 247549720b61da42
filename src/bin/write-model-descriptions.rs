//! Write `modelDescription/<modelIdentifier>.xml` for both models from their variable tables.
//! A unit test fails while the committed files differ from what this writes.

use ifsmo_fmu::model::{controller::Controller, plant::PlantModel, xml::model_description, Model};
use std::path::PathBuf;

fn write<M: Model>(dir: &PathBuf) -> std::io::Result<()> {
    let path = dir.join(format!("{}.xml", M::info().model_identifier));
    std::fs::write(&path, model_description::<M>())?;
    println!("wrote {}", path.display());
    Ok(())
}

fn main() -> std::io::Result<()> {
    let dir = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("modelDescription"));
    std::fs::create_dir_all(&dir)?;
    write::<Controller>(&dir)?;
    write::<PlantModel>(&dir)
}
