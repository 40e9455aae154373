//! `aro explain CODE`: the error index's entry for a code (what it means, a model that
//! produces it, how to fix it); `aro explain` alone lists every code with its title.

use aro::driver::run::Exit;
use aro::error::explain;

/// Prints the entry of `code` (`E0601`, `e0601` or `0601`), or the list of codes.
pub fn explain_cmd(code: Option<&str>) -> Exit {
    let Some(code) = code else {
        for e in explain::INDEX {
            println!("{}  {}", e.code, e.title);
        }
        return Exit::Success;
    };
    let code = code.trim().to_ascii_uppercase();
    let code = if code.bytes().all(|c| c.is_ascii_digit()) {
        format!("E{code}")
    } else {
        code
    };
    match explain::explain(&code) {
        Some(e) => {
            println!("{}: {}\n\n{}", e.code, e.title, e.text);
            Exit::Success
        }
        None => {
            eprintln!("error: `{code}` is not an error code of aro; `aro explain` lists them");
            Exit::Usage
        }
    }
}
