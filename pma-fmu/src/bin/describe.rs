//! `pma-fmu-describe DIR`: writes `DIR/pma/modelDescription.xml` and
//! `DIR/pma_plant/modelDescription.xml` for the library of this build
//! (`cargo xtask fmu` packs them with the library into the FMUs).

use pma_fmu::model_description::{model_description, Which};
use std::path::PathBuf;
use std::process::ExitCode;

fn main() -> ExitCode {
    let Some(dir) = std::env::args_os().nth(1).map(PathBuf::from) else {
        eprintln!("usage: pma-fmu-describe DIR");
        return ExitCode::from(2);
    };
    for which in Which::ALL {
        let d = dir.join(which.model_identifier());
        let path = d.join("modelDescription.xml");
        if let Err(e) = std::fs::create_dir_all(&d)
            .and_then(|()| std::fs::write(&path, model_description(which)))
        {
            eprintln!("error: cannot write {}: {e}", path.display());
            return ExitCode::FAILURE;
        }
        println!("{}", path.display());
    }
    ExitCode::SUCCESS
}
