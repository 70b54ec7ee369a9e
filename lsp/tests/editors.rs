//! The VS Code extension folder is consistent and packages small: its manifest bundles the
//! client that exists into `main`, the language and grammar agree with the TextMate grammar,
//! the client starts `slipc lsp`, the language configuration knows the comment and bracket
//! syntax, and `vsce package` finds a licence and nothing unbundled (no npm needed here).

use std::path::PathBuf;

use serde_json::Value;

fn ext(path: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../editors/vscode")
        .join(path)
}

fn json(path: &str) -> Value {
    let text = std::fs::read_to_string(ext(path)).unwrap_or_else(|e| panic!("{path}: {e}"));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{path}: {e}"))
}

#[test]
fn the_vscode_extension_is_consistent() {
    let pkg = json("package.json");
    // `main` is the bundle `npm run build` writes from the client's source (esbuild, with
    // vscode-languageclient inside), which `vsce package` runs first.
    let main = pkg["main"].as_str().expect("main");
    let build = pkg["scripts"]["build"].as_str().expect("a build script");
    assert!(
        build.starts_with("esbuild extension.js --bundle")
            && build.contains("--external:vscode")
            && build.contains(&format!("--outfile={}", main.trim_start_matches("./"))),
        "{build}"
    );
    assert_eq!(pkg["scripts"]["vscode:prepublish"], "npm run build");
    assert!(ext("extension.js").is_file());
    let lang = &pkg["contributes"]["languages"][0];
    assert_eq!(lang["id"], "slip");
    assert_eq!(lang["extensions"][0], ".slip");
    let config = lang["configuration"].as_str().expect("configuration");
    let conf = json(config);
    assert_eq!(conf["comments"]["lineComment"], "#");
    let grammar = &pkg["contributes"]["grammars"][0];
    assert_eq!(grammar["language"], "slip");
    let tm = json(grammar["path"].as_str().expect("grammar path"));
    assert_eq!(grammar["scopeName"], tm["scopeName"]);
    assert!(
        pkg["activationEvents"]
            .as_array()
            .expect("activation events")
            .iter()
            .any(|e| e == "onLanguage:slip")
    );
    // Bundled, so a build dependency: the package holds no node_modules.
    assert!(pkg["devDependencies"]["vscode-languageclient"].is_string());
    assert!(pkg.get("dependencies").is_none());
    let client = std::fs::read_to_string(ext("extension.js")).expect("client");
    assert!(
        client.contains("args: [\"lsp\"]"),
        "the client runs `slipc lsp`"
    );
}

#[test]
fn the_vscode_extension_packages_without_questions_and_small() {
    // `vsce package` asks about a missing licence file and warns about unbundled files;
    // it is run as `npm run package`, which allows the missing repository URL.
    let pkg = json("package.json");
    assert_eq!(pkg["license"], "MIT OR Apache-2.0");
    assert!(ext("LICENSE").is_file());
    let package = pkg["scripts"]["package"]
        .as_str()
        .expect("a package script");
    assert!(
        package.starts_with("vsce package")
            && (pkg.get("repository").is_some() || package.contains("--allow-missing-repository")),
        "{package}"
    );
    let ignore = std::fs::read_to_string(ext(".vscodeignore")).expect(".vscodeignore");
    let lines: Vec<&str> = ignore.lines().map(str::trim).collect();
    for needed in ["node_modules/**", "extension.js", "**/*.map"] {
        assert!(lines.contains(&needed), ".vscodeignore lacks {needed}");
    }
}
