// DuckDB (npm @duckdb/node-api) as the LeRobot parquet judge (CommonJS; NODE_PATH finds it).
//   node lerobot_duckdb.cjs dump DIR       every *.parquet under DIR as JSON:
//                                          {relative path: {rows, columns: {name: [values]}}}
//   node lerobot_duckdb.cjs write SPEC     writes the tables of SPEC (JSON: [{path, jsonl,
//                                          columns: {name: duckdb type}}]) as parquet files,
//                                          DuckDB's own writer, snappy
'use strict';
const fs = require('fs');
const path = require('path');
const { DuckDBInstance } = require('@duckdb/node-api');

function toJson(v) {
  if (v === null || v === undefined) return 'null';
  if (typeof v === 'bigint') return v.toString();
  if (typeof v === 'number') return Number.isFinite(v) ? JSON.stringify(v) : JSON.stringify(String(v));
  if (typeof v === 'boolean' || typeof v === 'string') return JSON.stringify(v);
  if (Array.isArray(v)) return '[' + v.map(toJson).join(',') + ']';
  if (v.items !== undefined && Array.isArray(v.items)) return toJson(v.items);
  return '{' + Object.keys(v).map((k) => JSON.stringify(k) + ':' + toJson(v[k])).join(',') + '}';
}

function parquetFiles(dir) {
  const out = [];
  for (const e of fs.readdirSync(dir, { withFileTypes: true })) {
    const p = path.join(dir, e.name);
    if (e.isDirectory()) out.push(...parquetFiles(p));
    else if (e.name.endsWith('.parquet')) out.push(p);
  }
  return out.sort();
}

const q = (s) => s.replace(/'/g, "''");

async function main() {
  const [mode, arg] = process.argv.slice(2);
  const db = await DuckDBInstance.create(':memory:');
  const conn = await db.connect();
  if (mode === 'dump') {
    const parts = [];
    for (const f of parquetFiles(arg)) {
      const r = await conn.runAndReadAll(`SELECT * FROM read_parquet('${q(f)}')`);
      const names = r.columnNames();
      const rows = r.getRowObjectsJS();
      const cols = {};
      for (const n of names) cols[n] = rows.map((row) => row[n]);
      parts.push(JSON.stringify(path.relative(arg, f)) + ':' + toJson({ rows: rows.length, columns: cols }));
    }
    process.stdout.write('{' + parts.join(',') + '}\n');
  } else if (mode === 'write') {
    const spec = JSON.parse(fs.readFileSync(arg, 'utf8'));
    for (const t of spec) {
      fs.mkdirSync(path.dirname(t.path), { recursive: true });
      const cols = Object.entries(t.columns).map(([k, v]) => `'${q(k)}': '${v}'`).join(', ');
      await conn.run(`COPY (SELECT * FROM read_json('${q(t.jsonl)}', format='newline_delimited', ` +
                     `columns={${cols}})) TO '${q(t.path)}' (FORMAT parquet, COMPRESSION snappy)`);
    }
  } else {
    throw new Error('usage: lerobot_duckdb.cjs dump DIR | write SPEC');
  }
}

main().catch((e) => {
  console.error('lerobot_duckdb: ' + e.message);
  process.exit(1);
});
