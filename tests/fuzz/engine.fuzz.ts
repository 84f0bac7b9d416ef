// Fuzzing the two things a page takes from outside: stimulus links (decodeStimulus on mutated and
// random links) and the wasm Engine (random sequences of its calls with random and mutated arguments:
// marker files, options JSON, arrays of wrong lengths, NaN). Every call must either work or throw a
// JS Error; a panic crossing the wasm boundary shows as a WebAssembly.RuntimeError and fails the run.
// Time per part from FUZZ_SECONDS (default 10); a seed from FUZZ_SEED (default: the clock) is printed
// so that a failure can be replayed.
import { describe, expect, it } from 'vitest';
import { readFileSync } from 'node:fs';
import { fileURLToPath } from 'node:url';
import { LinkError } from '../../web/src/app/link';
import { decodeStimulus, encodeStimulus as linkOf } from '../../web/src/worker/link-codec';
import { loadCore } from '../wasm/load';
import { paperStimulus } from '../wasm/stimulus-fixture';

loadCore();
const encodeStimulus = (s: Parameters<typeof linkOf>[0]) => linkOf(s).hash;

const SECONDS = Number(process.env.FUZZ_SECONDS ?? 10);
const SEED = Number(process.env.FUZZ_SEED ?? Date.now() % 2 ** 31);
const SHARED = process.env.FACEDYN_SHARED ?? fileURLToPath(new URL('../../../shared', import.meta.url));

/** xorshift32: reproducible from the seed. */
function rng(seed: number) {
  let s = seed >>> 0 || 1;
  const next = () => {
    s ^= s << 13;
    s >>>= 0;
    s ^= s >>> 17;
    s ^= s << 5;
    s >>>= 0;
    return s / 2 ** 32;
  };
  return { next, int: (n: number) => Math.floor(next() * n), pick: <T>(a: T[]) => a[Math.floor(next() * a.length)] };
}

function mutate(r: ReturnType<typeof rng>, bytes: Uint8Array): Uint8Array {
  const b = Uint8Array.from(bytes);
  const edits = 1 + r.int(8);
  for (let k = 0; k < edits; k++) b[r.int(b.length)] = r.int(256);
  return r.next() < 0.3 ? b.subarray(0, r.int(b.length + 1)) : b;
}

const report = (what: string, n: number, extra = '') =>
  console.log(`fuzz ${what}: ${n} cases in ${SECONDS} s (seed ${SEED})${extra}`);

describe('fuzz', () => {
  it('stimulus links: mutated or random, refused with a LinkError or decoded to finite values', () => {
    const r = rng(SEED);
    const expectAt = { modelVersion: '0.1.0', rateHz: 60 };
    const frames = 120;
    const c = new Float64Array(7 * frames).map((_, i) => Math.abs(Math.sin(i * 0.37)));
    const j = new Float64Array(frames).map((_, i) => 0.1 * Math.sin(i * 0.05));
    const good = encodeStimulus(
      paperStimulus(c, j, {
        manipulation: { amplitude: 1, timeScale: 1, frameRange: null, lowpassHz: null, source: 'fuzz' },
      }),
    );
    // and one that carries a talker's face and the head's motion
    const head = Float64Array.from(
      { length: 7 * frames },
      (_, i) => [0, Math.sin(0.01 * Math.floor(i / 7)), 0, Math.cos(0.01 * Math.floor(i / 7)), 0.001, 0, 0][i % 7],
    );
    const face = {
      landmarks: [0, 13, 14, 61, 291].map(
        (n, k) => [n, [0.01 * k, 0.02, -0.01 * k]] as [number, [number, number, number]],
      ),
      smoothing_m: 0.0005,
    };
    const good2 = encodeStimulus({ ...decodeStimulus(good, expectAt), face, head });
    const alphabet = 'ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789-_=.#$%s';
    const t0 = Date.now();
    let n = 0;
    let decoded = 0;
    while (Date.now() - t0 < SECONDS * 1000) {
      let link: string;
      const kind = r.int(3);
      const base = r.next() < 0.5 ? good : good2;
      if (kind === 0) {
        const chars = base.split('');
        for (let k = 1 + r.int(6); k > 0; k--) chars[4 + r.int(chars.length - 4)] = r.pick(alphabet.split(''));
        link = chars.join('');
      } else if (kind === 1) link = base.slice(0, r.int(base.length + 1));
      else link = 's=1.' + Array.from({ length: r.int(400) }, () => r.pick(alphabet.split(''))).join('');
      try {
        const d = decodeStimulus(link, expectAt);
        expect(
          d.commands.every(Number.isFinite) &&
            d.jaw.every(Number.isFinite) &&
            (d.head ?? []).every(Number.isFinite) &&
            (d.face?.landmarks ?? []).every((l) => l[1].every(Number.isFinite)),
        ).toBe(true);
        decoded++;
      } catch (e) {
        if (!(e instanceof LinkError))
          throw new Error(`seed ${SEED}, case ${n}: ${String(e)} for ${link.slice(0, 200)}`);
      }
      n++;
    }
    report('link decoder', n, `, ${decoded} decoded`);
    expect(n).toBeGreaterThan(0);
  });

  it('Engine: random call sequences never panic across the boundary', () => {
    const Engine = loadCore();
    const r = rng(SEED ^ 0x5bd1e995);
    const files = [
      'data/animface/JawMoCap.trc',
      'data/optotrak-c3d/Optotrak.c3d',
      'data/ndi-first-principles/test_optotrak_trimmed.tsv',
    ].map((p) => readFileSync(`${SHARED}/${p}`));
    const small = files.map((f) => f.subarray(0, Math.min(f.length, 60_000)));
    const json = [
      '{}',
      '{"solver":"powell"}',
      '{"solver":"x"}',
      '{"w_size":-1}',
      '{"max_evals_per_frame":3}',
      'null',
      '[',
      '{"frame_range":[0,30]}',
      '{"head":["ForeHead_M","ForeHead_L","ForeHead_R","NoseTop"],"frame_range":[0,20]}',
      '{"lowpass_hz":1e9}',
      '{"units":"km"}',
      '{"fill_gaps":5,"frame_range":[3,40]}',
      '{"solve_jaw":true}',
      '{"solve_jaw":"yes"}',
      '{"jaw":[],"jaw_dof":1,"frame_range":[0,30]}',
      '{"jaw_dof":7}',
    ];
    const nums = [0, -1, 1, 0.5, NaN, Infinity, -Infinity, 1e300, 2, 7, 60, 1e-12];
    const arr = (n: number) => Float64Array.from({ length: n }, () => r.pick(nums));
    let e = new Engine('{"version":1}');
    const calls: [string, () => unknown][] = [
      [
        'importFile',
        () =>
          e.importFile(
            mutate(r, r.pick(small)),
            r.pick(['auto', 'c3d', 'trc', 'ndi', 'csv', 'ndi-float', 'xyz']),
            r.pick(nums),
          ),
      ],
      ['importFile ok', () => e.importFile(r.pick(small), 'auto', 0)],
      ['prepare', () => e.prepare(r.pick(json))],
      ['loadExperiment1', () => e.loadExperiment1()],
      [
        'loadTrajectory',
        () => e.loadTrajectory(arr(3 * r.int(12)), r.pick(['["a"]', '["a","b"]', '[]', 'x']), r.pick([60, 30, NaN])),
      ],
      [
        'setCorrespondences',
        () =>
          e.setCorrespondences(
            r.pick([
              '{"tracked":[[0,61]]}',
              '{"tracked":[[0,1e9]]}',
              '{"tracked":[]}',
              '{}',
              '{"tracked":[[0,61]],"heldOut":[[1,291]]}',
            ]),
          ),
      ],
      ['setJawSeries', () => e.setJawSeries(arr(r.int(40)))],
      ['setJawPoses', () => e.setJawPoses(arr(r.int(40)), arr(r.pick([0, 2, 2 * r.int(40)])))],
      ['jawShiftSeries', () => e.jawShiftSeries()],
      [
        'stepFramePose',
        () =>
          e.stepFramePose(
            arr(r.pick([7, 7, 6])),
            r.pick([0, 0.05, NaN]),
            r.pick([0, 0.001, 0.05, -0.004, NaN]),
            r.pick([0, -0.001, 0.01, Infinity]),
          ),
      ],
      ['startInversion', () => e.startInversion(r.pick(json))],
      ['resumeInversion', () => e.resumeInversion(r.pick(json), arr(7 * r.int(4)))],
      ['invertNextFrame', () => e.invertNextFrame()],
      ['inversionReportJson', () => e.inversionReportJson()],
      ['inversionCommands', () => e.inversionCommands()],
      ['inversionCommandsRange', () => e.inversionCommandsRange(r.int(300), r.pick([r.int(300), 0, 2 ** 32 - 1]))],
      ['stepFrame', () => e.stepFrame(arr(r.pick([7, 7, 7, 6])), r.pick([0, 0.05, 0.3, -1, NaN]))],
      ['snapshot/restore', () => e.restore(r.next() < 0.5 ? e.snapshot() : mutate(r, e.snapshot()))],
      ['writePositions', () => e.writePositions(new Float32Array(r.pick([3 * 468, 10])))],
      ['writeTargetsF32', () => e.writeTargetsF32(r.int(50), new Float32Array(r.int(100)))],
      ['writeInversionPositions', () => e.writeInversionPositions(new Float32Array(3 * 468))],
      ['reset', () => e.reset()],
      // the parallel inversion's pieces: plans, segments, parts (mutated or not), stitching
      ['segmentPlanJson', () => e.segmentPlanJson(r.pick([0, 1, 2, 4, 1e9]), r.pick([0, 10, 60, 1e9]))],
      ['startSegment', () => e.startSegment(r.pick(json), r.int(30), r.int(40), r.int(60), r.pick([0, 0, 5, 1e9]))],
      ['segmentStep', () => e.segmentStep()],
      ['finishSegment', () => e.finishSegment(r.next() < 0.3)],
      [
        'addSegmentPart',
        () => {
          const json =
            r.next() < 0.5
              ? e.finishSegment(false)
              : r.pick([
                  '{}',
                  '{"warm_from":0,"start":0,"end":1,"evals":0,"frames":[],"stopped":null}',
                  '{"warm_from":0,"start":0,"end":1,"evals":0,"frames":[[0.1,1,1,"converged"]],"stopped":null,"jaw":[9]}',
                  'x',
                ]);
          const c = new Float64Array(e.segmentPartCommands());
          const t = new Float64Array(e.segmentPartTrail());
          return e.addSegmentPart(
            r.next() < 0.3 ? new TextDecoder().decode(mutate(r, new TextEncoder().encode(json))) : json,
            r.next() < 0.3 ? arr(c.length + 1) : c,
            t,
          );
        },
      ],
      [
        'addSegmentPartFrames',
        () => {
          const c = new Float64Array(e.segmentPartCommands());
          const t = new Float64Array(e.segmentPartTrail());
          return e.addSegmentPartFrames(r.next() < 0.3 ? arr(r.int(50)) : c, r.next() < 0.3 ? arr(r.int(50)) : t);
        },
      ],
      ['stitchSegments', () => e.stitchSegments()],
      ['segmentSourceJson', () => e.segmentSourceJson()],
      ['targetsRange', () => e.targetsRange(r.int(50), r.int(60))],
      // a talker's face from landmarks (a link's): random ones, or the preparation's own; the head's motion
      ['headPose', () => e.headPose()],
      ['setShowGenericFace', () => e.setShowGenericFace(r.next() < 0.5)],
      [
        'newAdapted',
        () => {
          let nodes = Uint32Array.from({ length: r.int(12) }, () =>
            r.pick([0, 1, 13, 14, 61, 291, 152, 467, 468, 1e9]),
          );
          let xyz = arr(3 * nodes.length + (r.next() < 0.2 ? 1 : 0)).map((v) => v * 0.01);
          if (r.next() < 0.5) {
            try {
              const face = JSON.parse(e.prepare('{"adapt":true,"frame_range":[0,30]}')).adapt?.config;
              if (face)
                [nodes, xyz] = [
                  Uint32Array.from(face.landmarks.map((l: [number, number[]]) => l[0])),
                  Float64Array.from(face.landmarks.flatMap((l: [number, number[]]) => l[1])),
                ];
            } catch {
              // no recording to adapt to: the random landmarks then
            }
          }
          let a = Engine.newAdapted(
            Engine.configJsonFor(r.pick(['face', 'paper'])),
            nodes,
            xyz,
            r.pick([0, 0.0005, -1, NaN, 1]),
          );
          // go on with the talker's face half the time
          if (r.next() < 0.5) [e, a] = [a, e];
          a.free();
        },
      ],
    ];
    const t0 = Date.now();
    let n = 0;
    let threw = 0;
    const trail: string[] = [];
    while (Date.now() - t0 < SECONDS * 1000) {
      const [name, call] = r.pick(calls);
      trail.push(name);
      if (trail.length > 30) trail.shift();
      try {
        call();
      } catch (err) {
        if (err instanceof WebAssembly.RuntimeError || !(err instanceof Error))
          throw new Error(
            `seed ${SEED}: a panic crossed the boundary in ${name} after ${trail.join(' → ')}: ${String(err)}`,
          );
        threw++;
      }
      n++;
      if (n % 500 === 0) {
        e.free();
        e = new Engine('{"version":1}');
      }
    }
    e.free();
    report('Engine calls', n, `, ${threw} refused with an error`);
    expect(n).toBeGreaterThan(0);
  });
});
