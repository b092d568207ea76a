// Judge helper: zstd compression with @foxglove/wasm-zstd (not d3p's libzstd binding).
//   node zstd_tool.cjs file IN OUT        one zstd frame of the whole file (rosbag2 FILE mode)
//   node zstd_tool.cjs blobs IN.json OUT.json   every blob one zstd frame (MESSAGE mode)
"use strict";
const fs = require("fs");
const zstd = require("@foxglove/wasm-zstd");
zstd.isLoaded.then(() => {
  const [mode, input, output] = process.argv.slice(2);
  if (mode === "file") {
    fs.writeFileSync(output, zstd.compress(fs.readFileSync(input), 3));
  } else {
    const blobs = JSON.parse(fs.readFileSync(input, "utf8"));
    for (const b of blobs) b.hex = Buffer.from(zstd.compress(Buffer.from(b.hex, "hex"), 3)).toString("hex");
    fs.writeFileSync(output, JSON.stringify(blobs));
  }
});
