// Judge: counts the messages per topic of an MCAP with @mcap/core's stream reader (not d3p's)
// and prints {"topic": count, ...}; checks every CDR blob starts with a CDR_LE header.
//   node read_mcap.cjs FILE.mcap
"use strict";
const fs = require("fs");
const { McapStreamReader } = require("@mcap/core");
const reader = new McapStreamReader({ validateCrcs: true });
reader.append(fs.readFileSync(process.argv[2]));
const channels = new Map(), counts = {};
let footer = false;
for (let rec; (rec = reader.nextRecord()); ) {
  if (rec.type === "Channel") channels.set(rec.id, rec);
  if (rec.type === "Footer") footer = true;
  if (rec.type === "Message") {
    const ch = channels.get(rec.channelId);
    if (ch.messageEncoding !== "cdr") throw new Error(ch.topic + ": encoding " + ch.messageEncoding);
    if (rec.data[0] !== 0 || rec.data[1] !== 1) throw new Error(ch.topic + ": not CDR_LE");
    counts[ch.topic] = (counts[ch.topic] || 0) + 1;
  }
}
if (!footer) throw new Error("no footer");
console.log(JSON.stringify(counts));
