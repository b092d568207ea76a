// Runs BUNDLE/encoder.onnx and BUNDLE/denoiser.onnx with ONNX Runtime (onnxruntime-node) on the
// inputs in DIR and compares every output with LibTorch's (DIR/manifest.json) within 1e-4.
// Usage: node ort_check.js BUNDLE DIR
const ort = require('onnxruntime-node');
const fs = require('fs');
const [bundle, dir] = process.argv.slice(2);
const manifest = JSON.parse(fs.readFileSync(dir + '/manifest.json'));
function load(e) {
  const b = fs.readFileSync(dir + '/' + e.name + '.bin');
  const ab = b.buffer.slice(b.byteOffset, b.byteOffset + b.length);
  return e.type === 'int64' ? new ort.Tensor('int64', new BigInt64Array(ab), e.shape)
                            : new ort.Tensor('float32', new Float32Array(ab), e.shape);
}
(async () => {
  let worst = 0, failed = false;
  for (const graph of ['encoder', 'denoiser']) {
    const session = await ort.InferenceSession.create(bundle + '/' + graph + '.onnx');
    const feeds = {};
    for (const e of manifest[graph].inputs) feeds[e.name] = load(e);
    const out = await session.run(feeds);
    for (const e of manifest[graph].outputs) {
      const want = load(e).data, got = out[e.name];
      if (!got) { console.log(graph + ': no output ' + e.name); failed = true; continue; }
      if (JSON.stringify(got.dims) !== JSON.stringify(e.shape)) {
        console.log(graph + '.' + e.name + ': dims ' + got.dims + ' != ' + e.shape); failed = true;
        continue;
      }
      let m = 0;
      for (let i = 0; i < want.length; ++i) m = Math.max(m, Math.abs(got.data[i] - want[i]));
      console.log(graph + '.' + e.name + ' ' + JSON.stringify(e.shape) + ' max |ORT - LibTorch| = ' + m);
      worst = Math.max(worst, m);
      if (!(m <= 1e-4)) failed = true;
    }
  }
  console.log(failed ? 'onnx runtime check: FAILED' : 'onnx runtime check: passed, worst ' + worst);
  process.exit(failed ? 1 : 0);
})().catch((err) => { console.log(String(err)); process.exit(1); });
