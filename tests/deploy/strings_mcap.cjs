// Prints the std_msgs/String messages of TOPIC in an MCAP, one data string a line, read with
// readers that are not d3p's (@mcap/core + @foxglove/rosmsg2-serialization).
//   node strings_mcap.cjs FILE.mcap TOPIC
"use strict";
const fs = require("fs");
const { McapStreamReader } = require("@mcap/core");
const { parse } = require("@foxglove/rosmsg");
const { MessageReader } = require("@foxglove/rosmsg2-serialization");

const [file, topic] = process.argv.slice(2);
const reader = new McapStreamReader({ validateCrcs: true });
reader.append(fs.readFileSync(file));
const channels = new Map();
const string = new MessageReader(parse("string data\n", { ros2: true }));
for (let r; (r = reader.nextRecord()) !== undefined;) {
  if (r.type === "Channel") channels.set(r.id, r.topic);
  if (r.type === "Message" && channels.get(r.channelId) === topic)
    process.stdout.write(string.readMessage(r.data).data + "\n");
}
