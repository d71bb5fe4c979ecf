// Run under Node: `node validate.mjs FILE…`. The Khronos glTF-Validator's report on each file, one JSON
// array on stdout: [{"file": F, "errors": n, "warnings": n, "messages": [code and pointer of each]}].
import { readFileSync } from 'node:fs';
import { validateBytes } from 'gltf-validator';

const out = [];
for (const file of process.argv.slice(2)) {
    const report = await validateBytes(new Uint8Array(readFileSync(file)));
    const issues = report.issues;
    out.push({
        file, errors: issues.numErrors, warnings: issues.numWarnings, version: report.validatorVersion,
        messages: issues.messages.map((m) => `${m.code} ${m.pointer || ''}: ${m.message}`),
    });
}
process.stdout.write(JSON.stringify(out));
