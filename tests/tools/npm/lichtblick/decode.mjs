// Decode CDR samples with Lichtblick's own ROS 2 parser and reader, as its Foxglove-WebSocket
// player does: @lichtblick/rosmsg's parse(schema, {ros2: true}) on each advertised ros2msg
// schema, then @lichtblick/rosmsg2-serialization's MessageReader (which reads with
// @lichtblick/cdr) on one message of it.
//
//   node decode.mjs samples.json
//
// samples.json: [{"topic", "schemaName", "schema", "cdr": <base64>}, ...]. Prints one JSON line
// per sample: {"topic", "ok": true, "types": [...], "message": {...}} or {"topic", "ok": false,
// "stage": "parse" | "read", "error": "..."}. BigInts become strings, typed arrays plain arrays,
// NaN and the infinities the strings 'nan', 'inf', '-inf'.
import { readFileSync } from 'node:fs';
import { createRequire } from 'node:module';

const require = createRequire(import.meta.url);
const { parse } = require('@lichtblick/rosmsg');
const { MessageReader } = require('@lichtblick/rosmsg2-serialization');

function plain(value) {
  if (typeof value === 'bigint') return value.toString();
  // JSON has no NaN or infinity (JSON.stringify would write null): name them
  if (typeof value === 'number' && !Number.isFinite(value)) {
    return Number.isNaN(value) ? 'nan' : (value > 0 ? 'inf' : '-inf');
  }
  if (ArrayBuffer.isView(value)) return Array.from(value, plain);
  if (Array.isArray(value)) return value.map(plain);
  if (value !== null && typeof value === 'object') {
    return Object.fromEntries(Object.entries(value).map(([k, v]) => [k, plain(v)]));
  }
  return value;
}

const samples = JSON.parse(readFileSync(process.argv[2], 'utf8'));
for (const sample of samples) {
  let definitions;
  try {
    definitions = parse(sample.schema, { ros2: true });
  } catch (error) {
    console.log(JSON.stringify({ topic: sample.topic, ok: false, stage: 'parse',
                                 error: String(error.message).split('\n')[0] }));
    continue;
  }
  try {
    const reader = new MessageReader(definitions);
    const message = reader.readMessage(Buffer.from(sample.cdr, 'base64'));
    console.log(JSON.stringify({ topic: sample.topic, ok: true,
                                 types: definitions.map((d) => d.name ?? sample.schemaName),
                                 message: plain(message) }));
  } catch (error) {
    console.log(JSON.stringify({ topic: sample.topic, ok: false, stage: 'read',
                                 error: String(error.message).split('\n')[0] }));
  }
}
