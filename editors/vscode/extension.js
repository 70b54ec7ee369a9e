// The VS Code client of the slipc language server: starts `slipc lsp` over stdio for .slip
// files. Everything the editor shows (diagnostics, hovers, completion, formatting, code
// lenses) comes from the server; this file only starts and stops it (docs/editor.md).
"use strict";

const vscode = require("vscode");
const { LanguageClient } = require("vscode-languageclient/node");

let client;

function activate(context) {
  const command = vscode.workspace.getConfiguration("slip").get("server.path", "slipc");
  const server = { command, args: ["lsp"] };
  client = new LanguageClient(
    "slip",
    "slipc language server",
    { run: server, debug: server },
    { documentSelector: [{ language: "slip" }] }
  );
  context.subscriptions.push(client);
  return client.start();
}

function deactivate() {
  return client ? client.stop() : undefined;
}

module.exports = { activate, deactivate };
