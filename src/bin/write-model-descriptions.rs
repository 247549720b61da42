//! Write `<modelIdentifier>.xml` for both models from their variable tables (default directory:
//! `modelDescription/`, which a unit test keeps fresh), and with `--html DIR` also the
//! `documentation/index.html` pages as `DIR/<modelIdentifier>.html`. Without a directory it also
//! regenerates `packaging/profiles/` (JSON and SSV files, docs/design.md §6). With `--html` it
//! also writes `DIR/SystemStructure.ssd` for `ClosedLoop.ssp`.

use ifsmo_fmu::model::{
    controller::Controller, doc::index_html, plant::PlantModel, xml::model_description, Model,
};
use std::path::{Path, PathBuf};

fn write<M: Model>(xml_dir: &Path, html_dir: Option<&Path>) -> std::io::Result<()> {
    let id = M::info().model_identifier;
    let path = xml_dir.join(format!("{id}.xml"));
    std::fs::write(&path, model_description::<M>())?;
    println!("wrote {}", path.display());
    if let Some(d) = html_dir {
        let path = d.join(format!("{id}.html"));
        std::fs::write(&path, index_html::<M>())?;
        println!("wrote {}", path.display());
    }
    Ok(())
}

fn main() -> std::io::Result<()> {
    let mut xml_dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("modelDescription");
    let mut html_dir: Option<PathBuf> = None;
    // The committed profiles are regenerated with the committed descriptions (default directory).
    let mut write_profiles = true;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        if a == "--html" {
            html_dir = args.next().map(PathBuf::from);
        } else {
            xml_dir = PathBuf::from(a);
            write_profiles = false;
        }
    }
    std::fs::create_dir_all(&xml_dir)?;
    if let Some(d) = &html_dir {
        std::fs::create_dir_all(d)?;
        let path = d.join("SystemStructure.ssd");
        std::fs::write(&path, ifsmo_fmu::model::ssp::ssd("paper", 0.06))?;
        println!("wrote {}", path.display());
    }
    write::<Controller>(&xml_dir, html_dir.as_deref())?;
    write::<PlantModel>(&xml_dir, html_dir.as_deref())?;
    if write_profiles {
        let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("packaging/profiles");
        std::fs::create_dir_all(&dir)?;
        for (name, text) in ifsmo_fmu::model::profiles::files() {
            std::fs::write(dir.join(&name), text)?;
        }
        println!("wrote {}/*.json, *.ssv", dir.display());
    }
    Ok(())
}
