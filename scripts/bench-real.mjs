// The real talkers' part of `npm run bench`: the four AnimFace takes judged on time no fitting stage
// saw (the last 30 % of each take after a 1-s gap, `--test-split 0.3`), three markers held out, every
// figure in the talker's millimetres beside the data-only floor of the same size (PCA with k = the fit's
// free numbers, learned on the training part).
//   real_generic     the default face;
//   real             the face adapted to the talker (a thin-plate-spline warp);
//   real_calibrated  the default face calibrated on the take's own training part (`--calibrate`);
//   real_profile     the default face with a profile calibrated on the other three takes (all of their
//                    frames; `facedyn calibrate --leave-one-out`), the take's own test part judged as above;
//   real_generic_predicted  the default face with each frame's first step from a predicted residual
//                    (`--predict-first-step`, an option: fewer simulations per frame);
//   real_reach       what limits the default face (`facedyn diagnose`): the test part inverted, with
//                    every command at zero (the jaw alone), and the jaw alone's residual fitted by the
//                    muscles' directions pulling and of either sign.
// Takes run two at a time (one per core of the benchmark machine).
import { execFile } from 'node:child_process';
import { promisify } from 'node:util';
import os from 'node:os';

const run = promisify(execFile);
export const TAKES = ['JawMoCap', 'CheeksMoCap', 'EyebrowsMoCap', 'NoseMoCap'];
const HELD_OUT = ['--held-out', 'Mouth_UpR1,Mouth_DownR,Chin_R2'];

const r3 = (v) => (v == null || !Number.isFinite(v) ? null : +v.toPrecision(4));

/// The keys of one take's test part (and a few of the whole take's).
function figures(r, calibrationSeconds) {
  const e = r.evaluation;
  const test = e.test ?? {};
  const train = e.train ?? {};
  const c = e.corrective;
  const testRms = test.table3?.median ?? null;
  const trainRms = train.table3?.median ?? null;
  return {
    rms_median_mm: r3(testRms),
    movement_mm: r3(e.table3?.movement),
    rms_over_movement: r3(test.rms_over_movement),
    pca_floor_mm: r3(test.pca_floor_mm),
    over_pca_floor: r3(test.over_pca_floor),
    pca7_mm: r3(test.pca7_mm),
    pca_k: test.pca_k ?? null,
    mean_rho_tracked: r3(test.mean_rho_tracked),
    mean_rho_held_out: r3(test.mean_rho_held_out),
    held_out_rms_mm: r3(test.held_out_rms_mm),
    pca_held_out_rms_mm: r3(test.pca_held_out_rms_mm),
    commands_at_bound: r3(test.commands_at_bound),
    train_rms_median_mm: r3(trainRms),
    test_over_train: r3(testRms != null && trainRms ? testRms / trainRms : null),
    all_rms_median_mm: r3(e.table3?.median),
    all_rms_median_model_mm: r3(e.table3_model_mm?.median),
    without_corrective_rms_mm: c ? r3(c.without_test_rms_mm) : null,
    correction_rms_mm: c ? r3(c.correction_rms_mm) : null,
    calibration_s: calibrationSeconds == null ? null : r3(calibrationSeconds),
    // the tissue scales the calibration kept (null: the default face's, or no calibration)
    tissue: r.calibration?.tissue ?? null,
    frames: r.frames,
    frames_per_second: +r.frames_per_second.toFixed(1),
    evals_per_frame: r3(r.evals_per_frame),
  };
}

async function invert(bin, file, extra) {
  const { stdout } = await run(bin, ['invert', file, ...HELD_OUT, '--test-split', '0.3', '--json', ...extra], {
    encoding: 'utf8',
    maxBuffer: 1 << 26,
  });
  return JSON.parse(stdout);
}

async function reach(bin, file) {
  const { stdout } = await run(bin, ['diagnose', file, ...HELD_OUT, '--test-split', '0.3', '--json'], {
    encoding: 'utf8',
    maxBuffer: 1 << 26,
  });
  const d = JSON.parse(stdout).diagnosis;
  const m = d.muscle_reach;
  return {
    test_rms_mm: r3(d.test_rms_mm),
    jaw_only_mm: r3(m.jaw_only_mm),
    pull_mm: r3(m.pull_mm),
    any_sign_mm: r3(m.any_sign_mm),
    corrected_mm: r3(d.test_rms_corrected_mm),
    slope_pooled: d.slope_pooled.map(r3),
  };
}

/// Each take's profile calibrated on the other three (all of their frames), by one `facedyn calibrate
/// --leave-one-out` (the same profiles as four calibrations apart; the inversions they share run once).
async function profilesFromOthers(bin, takes, dir) {
  const out = `${dir}/facedyn-bench-profiles`;
  const files = TAKES.map((t) => `${takes}/${t}.trc`);
  const { stdout } = await run(bin, ['calibrate', ...files, ...HELD_OUT, '--leave-one-out', '--out', out, '--json'], {
    encoding: 'utf8',
    maxBuffer: 1 << 26,
  });
  const r = JSON.parse(stdout);
  return Object.fromEntries(TAKES.map((t, k) => [t, r.profiles[k].out]));
}

/// At most `n` of `jobs` (functions returning promises) at once, results in order.
async function pool(jobs, n) {
  const results = new Array(jobs.length);
  let next = 0;
  const worker = async () => {
    while (next < jobs.length) {
      const k = next++;
      results[k] = await jobs[k]();
    }
  };
  await Promise.all(Array.from({ length: Math.min(n, jobs.length) }, worker));
  return results;
}

export async function realTalkers(bin, takes) {
  const jobs = [];
  const out = {
    real_generic: {},
    real_generic_predicted: {},
    real: {},
    real_calibrated: {},
    real_profile: {},
    real_reach: {},
  };
  // each job's wall-clock seconds, summed by kind
  const seconds = Object.fromEntries(Object.keys(out).map((k) => [k, 0]));
  const timed = (kind, job) => async () => {
    const t0 = performance.now();
    await job();
    seconds[kind] += (performance.now() - t0) / 1000;
  };
  for (const take of TAKES) {
    const file = `${takes}/${take}.trc`;
    jobs.push(timed('real_generic', async () => (out.real_generic[take] = figures(await invert(bin, file, [])))));
    jobs.push(
      timed(
        'real_generic_predicted',
        async () => (out.real_generic_predicted[take] = figures(await invert(bin, file, ['--predict-first-step']))),
      ),
    );
    jobs.push(timed('real', async () => (out.real[take] = figures(await invert(bin, file, ['--adapt'])))));
    jobs.push(
      timed('real_calibrated', async () => {
        const r = await invert(bin, file, ['--calibrate']);
        out.real_calibrated[take] = figures(r, r.calibration?.seconds);
      }),
    );
    jobs.push(timed('real_reach', async () => (out.real_reach[take] = await reach(bin, file))));
  }
  // the profiles first (the longest job), each take inverted with its own after the other jobs
  let ready;
  const profiles = new Promise((resolve, reject) => (ready = { resolve, reject }));
  jobs.unshift(
    timed('real_profile', async () => {
      try {
        ready.resolve(await profilesFromOthers(bin, takes, os.tmpdir()));
      } catch (e) {
        ready.reject(e);
        throw e;
      }
    }),
  );
  for (const take of TAKES) {
    const file = `${takes}/${take}.trc`;
    jobs.push(
      timed('real_profile', async () => {
        const p = (await profiles)[take];
        out.real_profile[take] = figures(await invert(bin, file, ['--profile', p]));
      }),
    );
  }
  await pool(jobs, Math.max(1, os.cpus().length));
  // in take order, whatever order the jobs finished in
  for (const k of Object.keys(out)) out[k] = Object.fromEntries(TAKES.map((t) => [t, out[k][t]]));
  for (const k of Object.keys(seconds)) seconds[k] = +seconds[k].toFixed(1);
  return { ...out, seconds };
}
