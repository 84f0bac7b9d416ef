// Export video: the stimulus the page plays, rendered frame by frame by the one renderer (`video.ts`)
// into a video file with exactly round(duration × fps) frames, and its per-frame timing CSV.
//
// For scripts and tests: `document.body.dataset.exportFrames` (frames written), `exportAudioStart`
// (seconds), `exportCodec`, `exportPhasesMs` (JSON: mean ms per output frame waiting for the worker's
// frame, drawing it and handing it to the encoder).
import type { App } from '../app/app';
import { baseName } from '../app/derived';
import { download } from '../page/dom';
import { $, body, num, showError, status } from '../page/page';
import { chooseEncoding, chosenAudio, job, renderVideo, stimulusView } from '../page/video';

async function exportVideo(app: App) {
  const s = app.commands.stimulus.call();
  if (!s || !app.engine.get() || job.running) return;
  const audioBuffer = await chosenAudio();
  if (typeof audioBuffer === 'string') return showError('audio', audioBuffer);
  const enc = await chooseEncoding(!!audioBuffer);
  if (typeof enc === 'string') return showError('export', enc);
  const offset = num('audio-offset') || 0;
  const progress = $('export-progress') as HTMLProgressElement;
  try {
    const out = await stimulusView(app, 'export-progress', 'export-cancel', () =>
      renderVideo(app, enc, s.jaw.length, s.rateHz, audioBuffer, offset, (i, n) => {
        progress.value = i / n;
        status.textContent = `exporting: frame ${i + 1} / ${n}`;
      }),
    );
    if (!out) {
      status.textContent = 'export cancelled';
      return;
    }
    const name = `${baseName(app)}-${enc.fps}fps`;
    download(`${name}.${enc.format}`, out.bytes, enc.format === 'mp4' ? 'video/mp4' : 'video/webm');
    download(`${name}-timing.csv`, out.timing, 'text/csv');
    if (out.audioStart !== null) body.exportAudioStart = String(out.audioStart);
    body.exportFrames = String(out.frames);
    body.exportCodec = out.codec;
    body.exportPhasesMs = JSON.stringify(out.phasesMs);
    status.textContent = `exported ${out.frames} frames at ${enc.fps} fps (${enc.format.toUpperCase()}, ${enc.video}${out.audioStart !== null ? ` + ${enc.audio}, audio at ${offset >= 0 ? '+' : ''}${(offset * 1000).toFixed(0)} ms` : ''}) and the timing CSV`;
  } catch (e) {
    showError('export', e instanceof Error ? e.message : String(e));
  }
}

/** Wires *Export video* and its Cancel (main.ts calls it once). */
export function createExportPanel(app: App) {
  $('export-video').addEventListener('click', () => void exportVideo(app));
  $('export-cancel').addEventListener('click', () => (job.cancelled = true));
}
