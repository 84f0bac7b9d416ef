// A scripted tour of the controls for the first view: each key pose is held, then released.

export interface KeyPose {
  label: string;
  commands: number[];
  jawDeg: number;
}

export const DEMO_POSES: KeyPose[] = [
  { label: 'rest', commands: [0, 0, 0, 0, 0, 0, 0], jawDeg: 0 },
  { label: 'smile (LAO+ZYG)', commands: [0.2, 1, 0, 0, 0, 0, 0], jawDeg: 2 },
  { label: 'open jaw', commands: [0, 0, 0, 0.4, 0, 0, 0], jawDeg: 12 },
  { label: 'pucker (OOS+OOI)', commands: [0, 0, 0, 0, 0.3, 1, 1], jawDeg: 1 },
  { label: 'frown (DAO+MENT)', commands: [0, 0, 1, 0.3, 0.8, 0, 0], jawDeg: 0 },
  { label: 'sneer (LLS)', commands: [1, 0, 0, 0, 0, 0.2, 0], jawDeg: 3 },
];

/** The pose at time t (s) of a loop that spends `hold` seconds on each pose, blending linearly for `blend` s. */
export function demoAt(t: number, hold = 1.6, blend = 0.5): KeyPose {
  const n = DEMO_POSES.length;
  const period = hold + blend;
  const k = Math.floor(t / period) % n;
  const u = (t % period) - hold;
  const a = DEMO_POSES[k];
  if (u <= 0) return a;
  const b = DEMO_POSES[(k + 1) % n];
  const w = u / blend;
  return {
    label: `${a.label} → ${b.label}`,
    commands: a.commands.map((c, i) => c + (b.commands[i] - c) * w),
    jawDeg: a.jawDeg + (b.jawDeg - a.jawDeg) * w,
  };
}
