// Persistence of the work in IndexedDB (store.ts): saved after each step and during an inversion;
// restored on load, an interrupted inversion resuming from its last saved frame.
import { S, store } from './state';
import { loadWork, saveWork, type Work } from './saved-work';
import { $, body, setWeights, showError, status } from '../ui/page';
import type { MuscleSet } from '../worker/protocol';
import { pairs } from './derived';

export function persist(state: Work['status']) {
  const { rec, prep, result } = S;
  if (!rec || !prep || prep.demo) return;
  S.lastSave = performance.now();
  const w: Work = {
    version: 1,
    fileName: rec.name,
    bytes: rec.bytes,
    format: rec.format,
    prepareOptions: S.lastPrepareOptions,
    correspondences: pairs(),
    calibration: store.get('calibration'),
    invertOptions: result?.options ?? null,
    commands: result ? Float64Array.from(result.commands) : null,
    muscles: S.info?.muscle_set ?? 'face',
    status: state,
    savedAt: Date.now(),
  };
  saveWork(w, (n) => (body.savedFrames = String(n))).catch((e) =>
    showError('saving the work', e instanceof Error ? e.message : String(e)),
  );
}

/** Restores the saved work, if any: the file is imported again (`reimport`: the recording panel's
 * import, given by the composition root) and the rest follows the events. */
export async function restoreWork(
  reimport: (name: string, bytes: ArrayBuffer, format: string, muscles: MuscleSet) => void,
): Promise<boolean> {
  const w = await loadWork();
  if (!w) return false;
  status.textContent = `restoring ${w.fileName}…`;
  S.savedCorrespondences = w.correspondences;
  S.savedCalibration = w.calibration ?? null;
  if (w.invertOptions) {
    ($('solver') as HTMLSelectElement).value = w.invertOptions.solver;
    ($('constraint') as HTMLSelectElement).value = w.invertOptions.constraint;
    setWeights(w.invertOptions.w_size, w.invertOptions.w_change);
  }
  if (w.status !== 'prepared' && w.commands) S.pendingResume = w.commands;
  S.restoringOptions = w.prepareOptions;
  // work saved before the whole face was on the paper's muscles
  reimport(w.fileName, w.bytes, w.format, w.muscles ?? 'paper');
  body.restored = w.status;
  return true;
}
