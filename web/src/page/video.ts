// The frame-exact video renderer: every output frame is rendered offline (seek, wait for the worker's
// frame, draw) and encoded with WebCodecs through mediabunny's muxer — MP4 (H.264 + AAC) where the
// browser can encode them, else WebM (VP9 + Opus, or VP8) — so the file has exactly round(duration ×
// fps) frames at exact timestamps, whatever the machine's speed. The speech audio is muxed at its
// offset (a positive offset starts it later; a negative one drops its first part), and a per-frame
// timing CSV is made beside the video. The one renderer: Export video (`export.ts`) and a stimulus
// set's videos (`set-files.ts`, and so `npm run render`) both use it.
import type { AudioCodec, AudioSampleSource, VideoCodec } from 'mediabunny';
import type { App } from '../app/app';
import { $, client, num, viewer, waitFrame } from './page';

/** mediabunny (the muxer and WebCodecs' codec choice), loaded with the first export: a third of the
 * page's script, which the first view does not need. */
const muxer = () => import('mediabunny');

/** The one export running (a video or a set's videos); Cancel sets `cancelled`. */
export const job = { cancelled: false, running: false };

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

/** The container and codecs an export is written in. */
export interface Encoding {
  format: 'mp4' | 'webm';
  video: VideoCodec;
  audio: AudioCodec | null;
  size: [number, number];
  fps: number;
}

/** The encoding the export panel's choices give (size, fps, whether there is audio): MP4 where the
 * browser encodes H.264 (and AAC), else WebM; a message when it can encode neither. */
export async function chooseEncoding(withAudio: boolean): Promise<Encoding | string> {
  const view = viewer.canvas;
  const size = exportSize(($('export-size') as HTMLSelectElement).value, view.width, view.height);
  if (typeof size === 'string') return size;
  const fps = num('export-fps');
  const [w, h] = size;
  const { getFirstEncodableAudioCodec, getFirstEncodableVideoCodec } = await muxer();
  const choices = [
    ['mp4', ['avc'], ['aac']],
    ['webm', ['vp9', 'vp8'], ['opus']],
  ] as const;
  for (const [format, videos, audios] of choices) {
    const video = await getFirstEncodableVideoCodec([...videos], { width: w, height: h });
    const audio = withAudio ? await getFirstEncodableAudioCodec([...audios]) : null;
    if (video && (!withAudio || audio)) return { format, video, audio, size, fps };
  }
  return 'this browser cannot encode H.264 or VP8/VP9 video with WebCodecs: use Record video or the PNG sequence';
}

/** The speech audio chosen in the panel, decoded; null without one; a message when it cannot be. */
export async function chosenAudio(): Promise<AudioBuffer | null | string> {
  const file = ($('audio') as HTMLInputElement).files?.[0];
  if (!file) return null;
  try {
    return await new OfflineAudioContext(1, 1, 48000).decodeAudioData(await file.arrayBuffer());
  } catch (e) {
    return `could not decode ${file.name}: ${e instanceof Error ? e.message : String(e)}`;
  }
}

/** A video rendered: the file's bytes, its timing CSV, and what the automation surface reports. */
export interface Rendered {
  bytes: ArrayBuffer;
  timing: string;
  frames: number;
  codec: string;
  audioStart: number | null;
  /** Mean ms per output frame spent waiting for the worker's frame (its simulation and message, less
   * what overlapped the last frame's encoding), drawing it offscreen, and handing it to the encoder
   * (the canvas captured and queued; the encoder's own work overlaps the next frames) */
  phasesMs: { frame: number; draw: number; encode: number };
}

/** Renders the stimulus the playback holds (`dataFrames` at `rateHz`) frame by frame into a video in
 * `enc`, the audio at `offsetS`; `progress(i, n)` every 10 frames; null when cancelled (`job`). The
 * caller hides the view's extras (`stimulusView`). */
export async function renderVideo(
  app: App,
  enc: Encoding,
  dataFrames: number,
  rateHz: number,
  audioBuffer: AudioBuffer | null,
  offsetS: number,
  progress: (i: number, n: number) => void,
): Promise<Rendered | null> {
  const { fps } = enc;
  const [w, h] = enc.size;
  const n = outputFrames(dataFrames, rateHz, fps);
  const mb = await muxer();
  const { AudioSampleSource, BufferTarget, CanvasSource, Mp4OutputFormat, Output, QUALITY_HIGH, WebMOutputFormat } = mb;
  // every frame is rendered as the view shows it by a renderer of its own into an offscreen canvas of
  // the chosen size, even (H.264 refuses odd sizes), and that canvas is encoded: nothing is copied
  // from the page's view, which is not redrawn meanwhile (with software GL the multisampled view
  // and its read-back were two thirds of an export's time: 45 → 15 ms a frame measured)
  const output = new Output({
    format: enc.format === 'mp4' ? new Mp4OutputFormat() : new WebMOutputFormat(),
    target: new BufferTarget(),
  });
  const video = new CanvasSource(viewer.renderOffscreen(w, h), {
    codec: enc.video,
    bitrate: QUALITY_HIGH,
    sizeChangeBehavior: 'contain',
  });
  output.addVideoTrack(video, { frameRate: fps });
  const audio = audioBuffer && enc.audio ? new AudioSampleSource({ codec: enc.audio, bitrate: QUALITY_HIGH }) : null;
  if (audio) output.addAudioTrack(audio);
  const timing = ['frame,time_s,data_frame'];
  // a round trip to the worker first: every frame of what it played before (another stimulus, just
  // replaced) has then arrived, and none can stand in for a frame asked for below
  await client.request({ type: 'frameAt', frame: 0, id: 0 }, 'positionsAt');
  await output.start();
  const ask = (i: number) => {
    const k = dataFrameAt(i / fps, rateHz, dataFrames);
    const shown = waitFrame(k);
    app.commands.seek.call(k);
    return shown;
  };
  let next = ask(0);
  const spent = { frame: 0, draw: 0, encode: 0 };
  let t0 = performance.now();
  const lap = (phase: keyof typeof spent) => {
    const t1 = performance.now();
    spent[phase] += t1 - t0;
    t0 = t1;
  };
  for (let i = 0; i < n; i++) {
    if (job.cancelled) {
      await next;
      await output.cancel();
      return null;
    }
    const t = i / fps;
    await next;
    lap('frame');
    viewer.renderOffscreen(w, h);
    lap('draw');
    // the worker simulates frame i + 1 while frame i is encoded (`add` captures the canvas at once)
    const added = video.add(t, 1 / fps);
    if (i + 1 < n) next = ask(i + 1);
    await added;
    lap('encode');
    timing.push(`${i},${t.toFixed(6)},${dataFrameAt(t, rateHz, dataFrames)}`);
    if (i % 10 === 0) progress(i, n);
  }
  const audioStart = audio && audioBuffer ? await addAudio(mb, audio, audioBuffer, offsetS, n / fps) : null;
  await output.finalize();
  const bytes = (output.target as InstanceType<typeof BufferTarget>).buffer;
  if (!bytes) throw new Error('the muxer produced no file');
  const codec = `${enc.format}:${enc.video}${enc.audio && audio ? `+${enc.audio}` : ''}`;
  const per = (v: number) => +(v / Math.max(1, n)).toFixed(2);
  const phasesMs = { frame: per(spent.frame), draw: per(spent.draw), encode: per(spent.encode) };
  return { bytes, timing: timing.join('\n') + '\n', frames: n, codec, audioStart, phasesMs };
}

/** Adds the speech audio at `offset` (s; positive: it starts later; negative: its first |offset| s are
 * dropped), cut at the video's end; returns where it starts (s), or null when none of it is left. */
async function addAudio(
  mb: Awaited<ReturnType<typeof muxer>>,
  audio: AudioSampleSource,
  buf: AudioBuffer,
  offset: number,
  duration: number,
) {
  const skip = Math.max(0, -offset);
  const start = Math.max(0, offset);
  const sr = buf.sampleRate;
  const len = Math.max(0, Math.min(buf.length - Math.round(skip * sr), Math.round((duration - start) * sr)));
  if (len === 0) return null;
  const ctx = new OfflineAudioContext(buf.numberOfChannels, len, sr);
  const src = ctx.createBufferSource();
  src.buffer = buf;
  src.connect(ctx.destination);
  src.start(0, skip);
  const cut = await ctx.startRendering();
  for (const sample of mb.AudioSample.fromAudioBuffer(cut, start)) {
    await audio.add(sample);
    sample.close();
  }
  return start;
}

/** Runs `f` with the view as a stimulus shows it — the face alone, no muscle lines or markers, the
 * page's view not redrawn — and the export's progress bar and Cancel shown; puts it all back after. */
export async function stimulusView<T>(app: App, progressId: string, cancelId: string, f: () => Promise<T>): Promise<T> {
  job.cancelled = false;
  job.running = true;
  const progress = $(progressId) as HTMLProgressElement;
  const cancel = $(cancelId) as HTMLButtonElement;
  progress.value = 0;
  progress.hidden = cancel.hidden = false;
  const wasPlaying = app.playing.get();
  viewer.setMusclesVisible(false);
  viewer.setMarkersVisible(false);
  viewer.pauseScreen(true);
  try {
    return await f();
  } finally {
    viewer.pauseScreen(false);
    viewer.setMusclesVisible(($('show-muscles') as HTMLInputElement).checked);
    viewer.setMarkersVisible(($('show-markers') as HTMLInputElement).checked);
    job.running = false;
    progress.hidden = cancel.hidden = true;
    if (wasPlaying) $('play').click();
  }
}
