// Frame-exact video export: every output frame is rendered offline (seek, wait for the worker's frame,
// draw) and encoded with WebCodecs through mediabunny's muxer — MP4 (H.264 + AAC) where the browser can
// encode them, else WebM (VP9 + Opus, or VP8) — so the file has exactly round(duration × fps) frames at
// exact timestamps, whatever the machine's speed. The speech audio is muxed at its offset (a positive
// offset starts it later; a negative one drops its first part), and a per-frame timing CSV is saved
// beside the video.
//
// For scripts and tests: `document.body.dataset.exportFrames` (frames written), `exportAudioStart`
// (seconds), `exportCodec`.
import {
  AudioSample,
  AudioSampleSource,
  BufferTarget,
  CanvasSource,
  Mp4OutputFormat,
  Output,
  QUALITY_HIGH,
  WebMOutputFormat,
  getFirstEncodableAudioCodec,
  getFirstEncodableVideoCodec,
  type AudioCodec,
  type VideoCodec,
} from 'mediabunny';
import { S } from '../app/state';
import { download } from './dom';
import { $, body, num, showError, status, viewer, waitFrame } from './page';
import { seek } from './transport';
import { baseName, currentStimulus } from './stimulus';

const job = { cancelled: false, running: false };

/** The data frame shown at output time `t` (s): the last one that has started. */
export function dataFrameAt(t: number, rateHz: number, frames: number): number {
  return Math.min(frames - 1, Math.max(0, Math.floor(t * rateHz + 1e-9)));
}

/** The export's size from the size choice (`view`: the view's, else `W×H`), rounded down to even
 * numbers; a message when it is not a size between 16 and 3840 × 2160. */
export function exportSize(choice: string, viewW: number, viewH: number): [number, number] | string {
  const m = /^(\d+)x(\d+)$/.exec(choice);
  const [w, h] = choice === 'view' ? [viewW, viewH] : m ? [Number(m[1]), Number(m[2])] : [NaN, NaN];
  if (!(w >= 16 && h >= 16 && w <= 3840 && h <= 2160))
    return `the export size ${choice.slice(0, 20)} (${w} × ${h}) is not between 16 × 16 and 3840 × 2160 pixels`;
  return [w & ~1, h & ~1];
}

/** Output frames for `frames` data frames at `rateHz` exported at `fps`. */
export function outputFrames(frames: number, rateHz: number, fps: number): number {
  return Math.round((frames / rateHz) * fps);
}

async function exportVideo() {
  const s = currentStimulus();
  if (!s || !S.info || job.running) return;
  const fps = num('export-fps');
  const n = outputFrames(s.jaw.length, s.rateHz, fps);
  const duration = n / fps;
  // every frame is rendered as the view shows it by a renderer of its own into an offscreen canvas of
  // the chosen size, even (H.264 refuses odd sizes), and that canvas is encoded: nothing is copied
  // from the page's view, which is not redrawn meanwhile (with software GL the multisampled view
  // and its read-back were two thirds of an export's time: 45 → 15 ms a frame measured)
  const view = viewer.canvas;
  const size = exportSize(($('export-size') as HTMLSelectElement).value, view.width, view.height);
  if (typeof size === 'string') return showError('export', size);
  const [w, h] = size;
  const mp4 = { video: ['avc'] as VideoCodec[], audio: ['aac'] as AudioCodec[] };
  const webm = { video: ['vp9', 'vp8'] as VideoCodec[], audio: ['opus'] as AudioCodec[] };
  const audioFile = ($('audio') as HTMLInputElement).files?.[0] ?? null;
  let pick: { format: 'mp4' | 'webm'; video: VideoCodec; audio: AudioCodec | null } | null = null;
  for (const [format, c] of [
    ['mp4', mp4],
    ['webm', webm],
  ] as const) {
    const video = await getFirstEncodableVideoCodec(c.video, { width: w, height: h });
    const audio = audioFile ? await getFirstEncodableAudioCodec(c.audio) : null;
    if (video && (!audioFile || audio)) {
      pick = { format, video, audio };
      break;
    }
  }
  if (!pick)
    return showError(
      'export',
      'this browser cannot encode H.264 or VP8/VP9 video with WebCodecs: use Record video or the PNG sequence',
    );
  let audioBuffer: AudioBuffer | null = null;
  if (audioFile) {
    try {
      const ctx = new OfflineAudioContext(1, 1, 48000);
      audioBuffer = await ctx.decodeAudioData(await audioFile.arrayBuffer());
    } catch (e) {
      return showError('audio', `could not decode ${audioFile.name}: ${e instanceof Error ? e.message : String(e)}`);
    }
  }
  const offset = num('audio-offset') || 0;
  const output = new Output({
    format: pick.format === 'mp4' ? new Mp4OutputFormat() : new WebMOutputFormat(),
    target: new BufferTarget(),
  });
  const video = new CanvasSource(viewer.renderOffscreen(w, h), {
    codec: pick.video,
    bitrate: QUALITY_HIGH,
    sizeChangeBehavior: 'contain',
  });
  output.addVideoTrack(video, { frameRate: fps });
  const audio = audioBuffer && pick.audio ? new AudioSampleSource({ codec: pick.audio, bitrate: QUALITY_HIGH }) : null;
  if (audio) output.addAudioTrack(audio);
  job.cancelled = false;
  job.running = true;
  const progress = $('export-progress') as HTMLProgressElement;
  const cancel = $('export-cancel') as HTMLButtonElement;
  progress.hidden = cancel.hidden = false;
  const wasPlaying = S.playing;
  const timing = ['frame,time_s,data_frame'];
  // a stimulus is the face alone: no muscle lines, no markers (the checkboxes are put back after)
  viewer.setMusclesVisible(false);
  viewer.setMarkersVisible(false);
  viewer.pauseScreen(true);
  try {
    await output.start();
    // the worker simulates frame i + 1 while frame i is encoded (`add` captures the canvas at once)
    const ask = (i: number) => {
      const k = dataFrameAt(i / fps, s.rateHz, s.jaw.length);
      const shown = waitFrame(k);
      seek(k);
      return shown;
    };
    let next = ask(0);
    for (let i = 0; i < n; i++) {
      if (job.cancelled) {
        await next;
        await output.cancel();
        status.textContent = `export cancelled at frame ${i} of ${n}`;
        return;
      }
      const t = i / fps;
      const k = dataFrameAt(t, s.rateHz, s.jaw.length);
      await next;
      viewer.renderOffscreen(w, h);
      const added = video.add(t, 1 / fps);
      if (i + 1 < n) next = ask(i + 1);
      await added;
      timing.push(`${i},${t.toFixed(6)},${k}`);
      if (i % 10 === 0) {
        progress.value = i / n;
        status.textContent = `exporting: frame ${i + 1} / ${n}`;
      }
    }
    if (audio && audioBuffer) {
      // positive offset: the audio starts later; negative: its first |offset| s are dropped; both cut
      // at the video's end
      const skip = Math.max(0, -offset);
      const start = Math.max(0, offset);
      const sr = audioBuffer.sampleRate;
      const len = Math.max(
        0,
        Math.min(audioBuffer.length - Math.round(skip * sr), Math.round((duration - start) * sr)),
      );
      if (len > 0) {
        const ctx = new OfflineAudioContext(audioBuffer.numberOfChannels, len, sr);
        const src = ctx.createBufferSource();
        src.buffer = audioBuffer;
        src.connect(ctx.destination);
        src.start(0, skip);
        const cut = await ctx.startRendering();
        for (const sample of AudioSample.fromAudioBuffer(cut, start)) await audio.add(sample);
        body.exportAudioStart = String(start);
      }
    }
    await output.finalize();
    const buf = (output.target as BufferTarget).buffer;
    if (!buf) throw new Error('the muxer produced no file');
    const name = `${baseName()}-${fps}fps`;
    download(`${name}.${pick.format}`, buf, pick.format === 'mp4' ? 'video/mp4' : 'video/webm');
    download(`${name}-timing.csv`, timing.join('\n') + '\n', 'text/csv');
    body.exportFrames = String(n);
    body.exportCodec = `${pick.format}:${pick.video}${pick.audio && audio ? `+${pick.audio}` : ''}`;
    status.textContent = `exported ${n} frames at ${fps} fps (${pick.format.toUpperCase()}, ${pick.video}${audio ? ` + ${pick.audio}, audio at ${offset >= 0 ? '+' : ''}${(offset * 1000).toFixed(0)} ms` : ''}) and the timing CSV`;
  } catch (e) {
    showError('export', e instanceof Error ? e.message : String(e));
  } finally {
    viewer.pauseScreen(false);
    viewer.setMusclesVisible(($('show-muscles') as HTMLInputElement).checked);
    viewer.setMarkersVisible(($('show-markers') as HTMLInputElement).checked);
    job.running = false;
    progress.hidden = cancel.hidden = true;
    if (wasPlaying) $('play').click();
  }
}

$('export-video').addEventListener('click', () => void exportVideo());
$('export-cancel').addEventListener('click', () => (job.cancelled = true));
