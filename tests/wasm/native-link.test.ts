// A stimulus link written by the native CLI (facedyn batch, in core-rs/tests/it/batch.rs, run before this
// by `npm test`) is read by the page's worker's decoder (the core's, compiled to wasm).
import { describe, expect, it } from 'vitest';
import { readFileSync } from 'node:fs';
import { fileURLToPath } from 'node:url';
import { MODEL_ID } from '../../web/src/app/link';
import { decodeStimulus } from '../../web/src/worker/link-codec';
import { loadCore } from './load';
import { CONTROLS_OF } from '../../web/src/worker/protocol';

loadCore();

describe('a link made by the native CLI', () => {
  it('decodes in the page to the batch recording’s 90 frames', () => {
    const path = fileURLToPath(new URL('../../core-rs/target/native-link.txt', import.meta.url));
    const link = readFileSync(path, 'utf8').trim();
    // the model's version is the core's (a link made by another version is refused: it would not replay exactly)
    const cargo = readFileSync(fileURLToPath(new URL('../../core-rs/Cargo.toml', import.meta.url)), 'utf8');
    const version = /^version\s*=\s*"([^"]+)"/m.exec(cargo)![1];
    expect(() => decodeStimulus(link, { modelVersion: '0.1.0-other', rateHz: 60 })).toThrow(/model version/);
    const s = decodeStimulus(link, { modelVersion: version, rateHz: 60 });
    expect(s.model.id).toBe(MODEL_ID);
    expect(s.jaw.length).toBe(90);
    // the batch inverts on the default face, the whole face: the link says so and carries its 20 series
    expect(s.muscles).toBe('face');
    expect(s.commands.length).toBe(CONTROLS_OF.face * 90);
    expect(s.commands.every((v) => Number.isFinite(v) && v >= 0 && v <= 1)).toBe(true);
    expect(s.manipulation.source).toBe('a.trc');
  });
});
