// The page's calibration (Engine.setTestSplit, Engine.calibrate, Engine.setProfileJson) against
// `facedyn invert --test-split 0.3 --calibrate` on the same 480 frames of JawMoCap (scripts/test.sh
// writes the CLI's report): the same rounds, gains and test-part figures, bit for bit; the page's copies
// of the report's and the calibration's types (protocol.ts) against what the core emits; and its bad
// input.
import { describe, expect, it } from 'vitest';
import { existsSync, readFileSync } from 'node:fs';
import { loadCore } from './load';
import { mismatches } from './fields';
import { dataFile, nativeReference } from './shared-data';

const Engine = loadCore();
const PREPARE = JSON.stringify({ held_out: ['Mouth_UpR1', 'Mouth_DownR', 'Chin_R2'], frame_range: [0, 479] });

function prepared(split: number) {
  const e = new Engine(Engine.defaultConfigJson());
  e.importFile(readFileSync(dataFile('animface/JawMoCap.trc')), 'auto', 0);
  e.setTestSplit(split);
  e.prepare(PREPARE);
  return e;
}

type Part = { table3: { median: number }; mean_rho_held_out: number | null; over_pca_floor: number | null };

describe('calibration in the page', () => {
  it('fits the same profile as the CLI and gives the same test-part figures, bit for bit', () => {
    const ref = nativeReference('calibrated');
    expect(existsSync(ref), `${ref} (made by scripts/test.sh)`).toBe(true);
    const native = JSON.parse(readFileSync(ref, 'utf8')) as {
      calibration: { gains: [string, number][]; rounds: { train_rms_mm: number }[]; frames: number };
      evaluation: { train: Part; test: Part };
    };
    const e = prepared(0.3);
    const stages: string[] = [];
    const c = JSON.parse(
      e.calibrate(Engine.recordingInversionOptionsJson(), '{}', (stage: string, f: number) => {
        stages.push(`${stage} ${f}`);
        return true;
      }),
    );
    expect(c.frames).toBe(native.calibration.frames);
    expect(c.frames).toBe(480 - 144 - 60); // the test part and the 1-s gap before it are not seen
    expect(c.profile.gains).toEqual(native.calibration.gains);
    expect(c.rounds.map((r: { train_rms_mm: number }) => r.train_rms_mm)).toEqual(
      native.calibration.rounds.map((r) => r.train_rms_mm),
    );
    expect(stages[0]).toMatch(/^default face /);
    expect(e.profileJson()).not.toBe('');
    // the profile through JSON (the page hands it from worker to worker, and saves it) is the same bits
    const direct = e.profileJson();
    e.setProfileJson(JSON.stringify(c.profile));
    expect(e.profileJson()).toBe(direct);
    e.startInversion(Engine.recordingInversionOptionsJson());
    while (e.invertNextFrame() !== 'null');
    const r = JSON.parse(e.inversionReportJson());
    expect(r.evaluation.units).toMatch(/talker/);
    // the page's copies of the report's and the calibration's types hold what the core emits
    const nested = {
      table3: 'RmsSummary',
      table3_model_mm: 'RmsSummary',
      tracked: 'Fit',
      held_out: 'Fit',
      train: 'EvaluationPart',
      test: 'EvaluationPart',
    };
    expect(mismatches('InversionReport', r, nested)).toEqual([]);
    expect(mismatches('CalibrationResult', c)).toEqual([]);
    // (the check can fail: a part that is not one, a field gone, a number that is a string)
    const { frames: _frames, ...noFrames } = r;
    expect(mismatches('InversionReport', { ...noFrames, evaluation: { ...r.evaluation, train: 3 } }, nested)).toEqual([
      'InversionReport.frames: missing (number)',
      'InversionReport.evaluation.train: not an object',
    ]);
    const t = { ...r.evaluation.test, table3: { ...r.evaluation.test.table3, median: '1' } };
    expect(mismatches('InversionReport', { ...r, evaluation: { ...r.evaluation, test: t } }, nested)).toEqual([
      'InversionReport.evaluation.test.table3.median: "1" is not number',
    ]);
    for (const part of ['train', 'test'] as const) {
      expect(r.evaluation[part].table3.median).toBe(native.evaluation[part].table3.median);
      expect(r.evaluation[part].over_pca_floor).toBe(native.evaluation[part].over_pca_floor);
    }
    // back to the default face's physics: the test part as without a calibration
    e.setProfileJson('');
    expect(e.profileJson()).toBe('');
    e.free();
  });

  it('refuses what it cannot do and changes nothing: a cancel, a short take, bad options, a bad profile', () => {
    const e = prepared(0.3);
    expect(() => e.calibrate('{}', '{}', () => false)).toThrow(/cancelled/);
    expect(e.profileJson()).toBe('');
    expect(() => e.calibrate('{}', '{"gain_rounds": 9}', () => true)).toThrow(/gain_rounds/);
    expect(() => e.calibrate('{}', '{"rounds": 1}', () => true)).toThrow(/rounds/);
    expect(() => e.setProfileJson('{"version": 1, "gains": [["LLS", 40]]}')).toThrow(/gain/);
    expect(() => e.setTestSplit(1.5)).toThrow(/test_split/);
    e.free();
    // 300 frames: too short for a 30 % test part
    const s = new Engine(Engine.defaultConfigJson());
    s.importFile(readFileSync(dataFile('animface/JawMoCap.trc')), 'auto', 0);
    s.setTestSplit(0.3);
    expect(() => s.prepare(JSON.stringify({ frame_range: [0, 299] }))).toThrow(/each part needs at least 2 s/);
    s.free();
  });
});
