// Judge: reads ROS 2 recordings with readers that are not d3p's and prints one JSON line per
// message in the same shape as ingest_dump_messages.
//   node read_ros2.cjs mcap FILE.mcap        (@mcap/core + @foxglove/rosmsg2-serialization)
//   node read_ros2.cjs blobs FILE.json       (CDR blobs extracted from a .db3 by Python sqlite3,
//                                             decoded with @foxglove/rosmsg-msgs-common types)
"use strict";
const fs = require("fs");
const crypto = require("crypto");
const { McapStreamReader } = require("@mcap/core");
const { parse } = require("@foxglove/rosmsg");
const { MessageReader } = require("@foxglove/rosmsg2-serialization");
const common = require("@foxglove/rosmsg-msgs-common");

const sha = (b) => crypto.createHash("sha256").update(b).digest("hex");
const ns = (t) => (BigInt(t.sec) * 1000000000n + BigInt(t.nanosec ?? t.nsec)).toString();
const arr = (a) => Array.from(a ?? []);

function decoded(type, m) {
  const t = type.replace("/msg/", "/");
  if (t === "sensor_msgs/Image")
    return { stamp_ns: ns(m.header.stamp), height: m.height, width: m.width, encoding: m.encoding,
             is_bigendian: m.is_bigendian ? 1 : 0, step: m.step, data_len: m.data.length,
             data_sha256: sha(m.data) };
  if (t === "sensor_msgs/CompressedImage")
    return { stamp_ns: ns(m.header.stamp), format: m.format, data_len: m.data.length,
             data_sha256: sha(m.data) };
  if (t === "sensor_msgs/JointState")
    return { stamp_ns: ns(m.header.stamp), name: m.name, position: arr(m.position),
             velocity: arr(m.velocity), effort: arr(m.effort) };
  if (t === "std_msgs/Float64MultiArray") return { data: arr(m.data) };
  if (t === "trajectory_msgs/JointTrajectory")
    return { stamp_ns: ns(m.header.stamp), joint_names: m.joint_names,
             points: m.points.map((p) => ({ positions: arr(p.positions), velocities: arr(p.velocities),
                                            time_from_start_ns: ns(p.time_from_start) })) };
  return undefined;
}
const KNOWN = new Set(["sensor_msgs/Image", "sensor_msgs/CompressedImage", "sensor_msgs/JointState",
                       "std_msgs/Float64MultiArray", "trajectory_msgs/JointTrajectory"]);

function emit(topic, type, logTime, data, reader) {
  const line = { topic, type, log_time_ns: logTime.toString(), sha256: sha(data), size: data.length };
  if (reader && KNOWN.has(type.replace("/msg/", "/"))) line.decoded = decoded(type, reader.readMessage(data));
  process.stdout.write(JSON.stringify(line) + "\n");
}

async function main() {
  const [mode, file] = process.argv.slice(2);
  if (mode === "mcap") {
    const zstd = require("@foxglove/wasm-zstd");
    await zstd.isLoaded;
    const lz4 = require("lz4js");
    const reader = new McapStreamReader({
      decompressHandlers: {
        zstd: (buf, size) => zstd.decompress(buf, Number(size)),
        lz4: (buf) => Uint8Array.from(lz4.decompress(buf)),
      },
      validateCrcs: true,
    });
    reader.append(fs.readFileSync(file));
    const schemas = new Map(), channels = new Map(), readers = new Map();
    for (let rec; (rec = reader.nextRecord()); ) {
      if (rec.type === "Schema") schemas.set(rec.id, rec);
      if (rec.type === "Channel") channels.set(rec.id, rec);
      if (rec.type !== "Message") continue;
      const ch = channels.get(rec.channelId);
      const sc = schemas.get(ch.schemaId);
      const type = sc ? sc.name : "";
      if (!readers.has(ch.id) && sc && KNOWN.has(type.replace("/msg/", "/"))) {
        const defs = parse(new TextDecoder().decode(sc.data), { ros2: true });
        readers.set(ch.id, new MessageReader(defs));
      }
      emit(ch.topic, type, rec.logTime, rec.data, readers.get(ch.id));
    }
  } else if (mode === "blobs") {
    const defs = common.ros2humble;
    for (const m of JSON.parse(fs.readFileSync(file, "utf8"))) {
      const short = m.type.replace("/msg/", "/");
      let reader;
      if (KNOWN.has(short)) reader = new MessageReader([defs[short], ...Object.values(defs)]);
      emit(m.topic, m.type, BigInt(m.log_time_ns), Buffer.from(m.hex, "hex"), reader);
    }
  } else {
    throw new Error("usage: read_ros2.cjs mcap FILE | blobs FILE.json");
  }
}
main().catch((e) => { console.error("error: " + (e.stack || e)); process.exit(1); });
