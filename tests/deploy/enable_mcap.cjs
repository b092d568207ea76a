// Writes an MCAP with one std_msgs/Bool `true` on TOPIC, with writers that are not d3p's
// (@mcap/core + @foxglove/rosmsg2-serialization), for `d3p replay-dds` to publish.
//   node enable_mcap.cjs OUT.mcap TOPIC
"use strict";
const fs = require("fs");
const { McapWriter, TempBuffer } = require("@mcap/core");
const { parse } = require("@foxglove/rosmsg");
const { MessageWriter } = require("@foxglove/rosmsg2-serialization");

async function main() {
  const [out, topic] = process.argv.slice(2);
  const buf = new TempBuffer();
  const w = new McapWriter({ writable: buf });
  await w.start({ profile: "ros2", library: "enable_mcap.cjs" });
  const schemaId = await w.registerSchema({ name: "std_msgs/msg/Bool", encoding: "ros2msg", data: new TextEncoder().encode("bool data\n") });
  const channelId = await w.registerChannel({ topic, messageEncoding: "cdr", schemaId, metadata: new Map() });
  const bw = new MessageWriter(parse("bool data\n", { ros2: true }));
  const t = 1000000000n;
  await w.addMessage({ channelId, sequence: 0, logTime: t, publishTime: t, data: bw.writeMessage({ data: true }) });
  await w.end();
  fs.writeFileSync(out, buf.get());
}
main().catch((e) => { console.error("error: " + (e.stack || e)); process.exit(1); });
