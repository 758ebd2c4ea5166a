// The committed OpenAPI snapshot must match what the server produces now, and the committed
// TypeScript types must be exactly what openapi-typescript generates from that snapshot.
// (Fix both with `make frontend-openapi`.)
import { execFileSync } from "node:child_process";
import { mkdtempSync, readFileSync, rmSync } from "node:fs";
import { tmpdir } from "node:os";
import path from "node:path";
import { describe, expect, it } from "vitest";

const FRONTEND = path.resolve(__dirname, "../..");
const ROOT = path.resolve(FRONTEND, "..");

describe("generated API client", () => {
  it("openapi.json is the server's current OpenAPI document", () => {
    const python = path.join(ROOT, ".venv/bin/python");
    const out = execFileSync(python, ["-c", [
      "import json, sys",
      "sys.argv = ['dump']",
      "sys.path.insert(0, 'frontend/scripts')",
      "from dump_openapi import current",
      "sys.stdout.write(current())",
    ].join("\n")], { cwd: ROOT, encoding: "utf8", maxBuffer: 64 << 20, env: { ...process.env, ESTUNE_REPO_ROOT: ROOT } });
    const committed = readFileSync(path.join(FRONTEND, "src/api/openapi.json"), "utf8");
    expect(committed === out, "src/api/openapi.json is stale: run `make frontend-openapi`").toBe(true);
  }, 60_000);

  it("schema.d.ts is generated from openapi.json", () => {
    const dir = mkdtempSync(path.join(tmpdir(), "estune-types-"));
    try {
      const target = path.join(dir, "schema.d.ts");
      const bin = path.join(FRONTEND, "node_modules/.bin/openapi-typescript");
      execFileSync(bin, ["src/api/openapi.json", "-o", target, "--default-non-nullable", "false"], { cwd: FRONTEND, stdio: "pipe" });
      const fresh = readFileSync(target, "utf8");
      const committed = readFileSync(path.join(FRONTEND, "src/api/schema.d.ts"), "utf8");
      expect(committed === fresh, "src/api/schema.d.ts is stale: run `make frontend-openapi`").toBe(true);
    } finally {
      rmSync(dir, { recursive: true, force: true });
    }
  }, 60_000);
});
