// The explorer at rest: once no node coordinate has changed by STILL_M or more from one frame to the
// next for STILL_FRAMES frames in a row with the same commands and jaw, the core worker neither steps
// nor sends (nor the page draws) it until they change. Stepping a face at rest
// changes nothing on the screen, and each frame drawn cost the page's processes ~1.8 cores of a 2-core
// machine with software GL (SwiftShader: 15.3 s of the GPU process's CPU and 2.6 s of the page's per
// 10 s of an idle explorer), a GPU and a battery elsewhere.

/** A change of a node coordinate from one frame to the next below which the face has not moved (m). */
export const STILL_M = 1e-7;
/** Frames in a row without a move after which the face is at rest (half a second at 60 Hz). */
export const STILL_FRAMES = 30;

/** Counts the explorer's frames in a row that did not move the face. */
export class Stillness {
  private frames = 0;
  private last: Float32Array | null = null;

  /** The positions of the frame just stepped. */
  note(positions: Float32Array) {
    const last = this.last;
    let moved = !last || last.length !== positions.length;
    for (let i = 0; !moved && i < positions.length; i++) moved = Math.abs(positions[i] - last![i]) >= STILL_M;
    this.frames = moved ? 0 : this.frames + 1;
    if (last && last.length === positions.length) last.set(positions);
    else this.last = positions.slice();
  }

  /** The commands, the jaw or the mode changed: count again. */
  reset() {
    this.frames = 0;
  }

  /** Whether the face is at rest. */
  get resting(): boolean {
    return this.frames >= STILL_FRAMES;
  }
}
