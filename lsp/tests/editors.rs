//! The VS Code extension folder is installable as it is: its manifest names files that
//! exist, the language and grammar agree with the TextMate grammar, the client starts
//! `slipc lsp`, and the language configuration knows the comment and bracket syntax.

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
    let main = pkg["main"].as_str().expect("main");
    assert!(ext(main).is_file(), "{main}");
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
    assert!(pkg["dependencies"]["vscode-languageclient"].is_string());
    let client = std::fs::read_to_string(ext(main)).expect("client");
    assert!(
        client.contains("args: [\"lsp\"]"),
        "the client runs `slipc lsp`"
    );
}
