// Writes the teleop plan as ROS 2 data with writers that are not d3p's:
// @foxglove/rosmsg2-serialization (CDR) + @mcap/core McapWriter (zstd or lz4 chunks), and the
// same CDR blobs as JSON for the .db3 writer (Python sqlite3).
//   node teleop_ros2.cjs PLAN.json OUT.mcap zstd|lz4 BLOBS.json
"use strict";
const fs = require("fs");
const { McapWriter, TempBuffer } = require("@mcap/core");
const { parse } = require("@foxglove/rosmsg");
const { MessageWriter } = require("@foxglove/rosmsg2-serialization");

const TIME = "int32 sec\nuint32 nanosec\n";
const HEADER = "builtin_interfaces/Time stamp\nstring frame_id\n";
const SEP = "\n" + "=".repeat(80) + "\n";
const deps = SEP + "MSG: std_msgs/Header\n" + HEADER + SEP + "MSG: builtin_interfaces/Time\n" + TIME;
const TYPES = {
  image: ["sensor_msgs/msg/Image",
          "std_msgs/Header header\nuint32 height\nuint32 width\nstring encoding\nuint8 is_bigendian\nuint32 step\nuint8[] data\n" + deps],
  jpeg: ["sensor_msgs/msg/CompressedImage", "std_msgs/Header header\nstring format\nuint8[] data\n" + deps],
  joints: ["sensor_msgs/msg/JointState",
           "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n" + deps],
};

function body(m) {
  const t = BigInt(m.stamp_ns);
  const header = { stamp: { sec: Number(t / 1000000000n), nanosec: Number(t % 1000000000n) }, frame_id: "f" };
  if (m.kind === "image")
    return { header, height: m.height, width: m.width, encoding: "rgb8", is_bigendian: 0,
             step: m.width * 3, data: Uint8Array.from(Buffer.from(m.rgb, "base64")) };
  if (m.kind === "jpeg")
    return { header, format: "jpeg", data: Uint8Array.from(Buffer.from(m.jpeg, "base64")) };
  return { header, name: m.name, position: Float64Array.from(m.position), velocity: [], effort: [] };
}

async function main() {
  const [planPath, out, codec, blobsPath] = process.argv.slice(2);
  const plan = JSON.parse(fs.readFileSync(planPath, "utf8"));
  const zstd = require("@foxglove/wasm-zstd");
  await zstd.isLoaded;
  const lz4 = require("lz4js");
  const buf = new TempBuffer();
  const w = new McapWriter({
    writable: buf, chunkSize: 64 * 1024,
    compressChunk: (data) => codec === "zstd"
      ? { compression: "zstd", compressedData: zstd.compress(data, 3) }
      : { compression: "lz4", compressedData: Uint8Array.from(lz4.compress(data)) },
  });
  await w.start({ profile: "ros2", library: "teleop_ros2.cjs" });
  const writers = {}, channels = {};
  for (const [kind, [name, text]] of Object.entries(TYPES)) {
    writers[kind] = new MessageWriter(parse(text, { ros2: true }));
    const schemaId = await w.registerSchema({ name, encoding: "ros2msg", data: new TextEncoder().encode(text) });
    channels[kind] = { schemaId, name };
  }
  const chanIds = {};
  const blobs = [];
  for (const m of plan.messages) {
    if (!(m.topic in chanIds))
      chanIds[m.topic] = await w.registerChannel({ topic: m.topic, messageEncoding: "cdr",
                                                   schemaId: channels[m.kind].schemaId, metadata: new Map() });
    const data = writers[m.kind].writeMessage(body(m));
    await w.addMessage({ channelId: chanIds[m.topic], sequence: 0, logTime: BigInt(m.log_ns),
                         publishTime: BigInt(m.log_ns), data });
    blobs.push({ topic: m.topic, type: channels[m.kind].name, log_ns: m.log_ns, hex: Buffer.from(data).toString("hex") });
  }
  await w.end();
  fs.writeFileSync(out, buf.get());
  if (blobsPath) fs.writeFileSync(blobsPath, JSON.stringify(blobs));
}
main().catch((e) => { console.error("error: " + (e.stack || e)); process.exit(1); });
