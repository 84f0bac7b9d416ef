// Persistence of the work in IndexedDB (saved-work.ts): it subscribes to the model and saves what it
// holds after each step and during an inversion; restored on load, an interrupted inversion resuming
// from its last saved frame (the restored pieces wait in the model's `restoring` until their step takes
// them).
import type { App } from './app';
import { loadWork, saveWork, type Work } from './saved-work';
import { body, showError, status } from '../page/page';
import { pairs } from './derived';

/** What the model holds to save: the recording, its preparation options, the correspondences, the
 * calibration, the inversion's options and commands so far, and where the work stands — null for the
 * demo or before a recording is prepared. */
export function work(app: App): Work | null {
  const rec = app.steps.get('recording');
  const prep = app.steps.get('preparation');
  const result = app.steps.get('inversion');
  if (!rec || !prep || prep.demo) return null;
  return {
    version: 1,
    fileName: rec.name,
    bytes: rec.bytes,
    format: rec.format,
    prepareOptions: app.prepareOptions.get(),
    correspondences: pairs(app),
    calibration: app.steps.get('calibration'),
    invertOptions: result?.options ?? null,
    // the run's own array (the save copies the blocks that changed)
    commands: result ? result.commands : null,
    muscles: app.engine.get()?.info.muscle_set ?? 'face',
    status: !result ? 'prepared' : result.done ? 'done' : 'inverting',
    savedAt: Date.now(),
  };
}

/** Saves the work whenever the model changes what `work` holds: once per task however many signals
 * changed in it, and a running inversion at most every 150 ms (its commands grow in place). */
export function createPersistence(app: App) {
  let scheduled = false;
  let last = 0;
  const save = () => {
    scheduled = false;
    const w = work(app);
    if (!w) return;
    last = performance.now();
    saveWork(w, (n) => (body.savedFrames = String(n))).catch((e) =>
      showError('saving the work', e instanceof Error ? e.message : String(e)),
    );
  };
  const schedule = () => {
    if (scheduled) return;
    scheduled = true;
    queueMicrotask(save);
  };
  for (const step of ['preparation', 'correspondences', 'calibration'] as const) app.steps.subscribe(step, schedule);
  app.markers.subscribe(schedule);
  app.steps.subscribe('inversion', (v) => {
    if (v && !v.done && performance.now() - last < 150) return;
    schedule();
  });
}

/** Restores the saved work, if any: the file is imported again and the rest follows the events. */
export async function restoreWork(app: App): Promise<boolean> {
  const w = await loadWork();
  if (!w) return false;
  status.textContent = `restoring ${w.fileName}…`;
  // the saved run's options, whole (the form shows them)
  if (w.invertOptions) app.invertOptions.set({ ...w.invertOptions });
  app.restoring.set({
    prepareOptions: w.prepareOptions,
    correspondences: w.correspondences,
    calibration: w.calibration ?? null,
    resume: w.status !== 'prepared' && w.commands ? w.commands : null,
  });
  // work saved before the whole face was on the paper's muscles
  app.commands.importBytes.call({ name: w.fileName, bytes: w.bytes, format: w.format, muscles: w.muscles ?? 'paper' });
  body.restored = w.status;
  return true;
}
