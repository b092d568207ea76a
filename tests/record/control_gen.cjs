// Writes the control recording of the record tests with writers that are not d3p's (@mcap/core +
// @foxglove/rosmsg2-serialization), on the clock of the teleop plan (teleop_gen.py):
//   /episode  std_msgs/String  "start" at +0.6 s, "stop" at +2.2 s (log time)
//   /cam_front/image_raw  one malformed Image at +1.0 s: 480x640 rgb8 declared, 12 bytes of data
//   /chatter  std_msgs/String "hello" at +0.2 s (a type no mapped topic accepts)
//   node control_gen.cjs PLAN.json OUT.mcap
"use strict";
const fs = require("fs");
const { McapWriter, TempBuffer } = require("@mcap/core");
const { parse } = require("@foxglove/rosmsg");
const { MessageWriter } = require("@foxglove/rosmsg2-serialization");

const SEP = "\n" + "=".repeat(80) + "\n";
const deps = SEP + "MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n" + SEP +
             "MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n";
const IMAGE = "std_msgs/Header header\nuint32 height\nuint32 width\nstring encoding\nuint8 is_bigendian\nuint32 step\nuint8[] data\n" + deps;

async function main() {
  const [planPath, out] = process.argv.slice(2);
  const t0 = BigInt(JSON.parse(fs.readFileSync(planPath, "utf8")).t0);
  const buf = new TempBuffer();
  const w = new McapWriter({ writable: buf });
  await w.start({ profile: "ros2", library: "control_gen.cjs" });
  const str = await w.registerSchema({ name: "std_msgs/msg/String", encoding: "ros2msg", data: new TextEncoder().encode("string data\n") });
  const img = await w.registerSchema({ name: "sensor_msgs/msg/Image", encoding: "ros2msg", data: new TextEncoder().encode(IMAGE) });
  const ep = await w.registerChannel({ topic: "/episode", messageEncoding: "cdr", schemaId: str, metadata: new Map() });
  const chat = await w.registerChannel({ topic: "/chatter", messageEncoding: "cdr", schemaId: str, metadata: new Map() });
  const cam = await w.registerChannel({ topic: "/cam_front/image_raw", messageEncoding: "cdr", schemaId: img, metadata: new Map() });
  const sw = new MessageWriter(parse("string data\n", { ros2: true }));
  const iw = new MessageWriter(parse(IMAGE, { ros2: true }));
  const at = (s) => t0 + BigInt(Math.round(s * 1e9));
  const add = async (channelId, t, data) =>
    w.addMessage({ channelId, sequence: 0, logTime: at(t), publishTime: at(t), data });
  await add(chat, 0.2, sw.writeMessage({ data: "hello" }));
  await add(ep, 0.6, sw.writeMessage({ data: "start" }));
  const t = at(1.0);
  await add(cam, 1.0, iw.writeMessage({
    header: { stamp: { sec: Number(t / 1000000000n), nanosec: Number(t % 1000000000n) }, frame_id: "f" },
    height: 480, width: 640, encoding: "rgb8", is_bigendian: 0, step: 1920, data: new Uint8Array(12) }));
  await add(ep, 2.2, sw.writeMessage({ data: "stop" }));
  await w.end();
  fs.writeFileSync(out, buf.get());
}
main().catch((e) => { console.error("error: " + (e.stack || e)); process.exit(1); });
