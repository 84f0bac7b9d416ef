// A scripted tour of the controls for the first view: each key pose is held, then released.

export interface KeyPose {
  label: string;
  commands: number[];
  jawDeg: number;
}

/** The tour's poses by control name: `needs` is the control that makes the pose (a pose whose control
 * the model lacks — the paper's muscles have no brows or eyelids — is left out); the others join in
 * where the model has them. */
const POSES: { label: string; needs: string | null; set: Record<string, number>; jawDeg: number }[] = [
  { label: 'rest', needs: null, set: {}, jawDeg: 0 },
  { label: 'smile (LAO+ZYG)', needs: 'LAO+ZYG', set: { LLS: 0.2, 'LAO+ZYG': 1, ZYGmin: 0.5, OOCo: 0.3 }, jawDeg: 2 },
  { label: 'brow raise (frontalis)', needs: 'FROlat', set: { FROmed: 1, FROlat: 1, LPS: 0.5 }, jawDeg: 0 },
  { label: 'open jaw', needs: 'DLI', set: { DLI: 0.4 }, jawDeg: 12 },
  { label: 'frown (corrugator + procerus)', needs: 'CORR+PROC', set: { 'CORR+PROC': 1, OOCo: 0.4 }, jawDeg: 0 },
  { label: 'pucker (OOS+OOI)', needs: 'OOS', set: { MENT: 0.3, OOS: 1, OOI: 1, INC: 0.5 }, jawDeg: 1 },
  { label: 'blink (palpebral orbicularis)', needs: 'OOCp', set: { OOCp: 1 }, jawDeg: 0 },
  { label: 'pout (DAO+MENT)', needs: 'DAO', set: { DAO: 1, DLI: 0.3, MENT: 0.8, PLAT: 0.4 }, jawDeg: 0 },
  { label: 'sneer (LLS)', needs: 'LLS', set: { LLS: 1, LLSAN: 0.8, OOS: 0.2 }, jawDeg: 3 },
];

/** The tour's key poses for a model with these controls (commands in its order). */
export function tourPoses(controls: string[]): KeyPose[] {
  // the bilateral set's halves (`LLS_R`, `LLS_L`) both take their muscle's command
  const base = (n: string) => n.replace(/_[RL]$/, '');
  const names = controls.map(base);
  return POSES.filter((p) => p.needs === null || names.includes(p.needs)).map((p) => ({
    label: p.label,
    commands: names.map((n) => p.set[n] ?? 0),
    jawDeg: p.jawDeg,
  }));
}

/** The pose at time t (s) of a loop that spends `hold` seconds on each pose, blending linearly for `blend` s. */
export function demoAt(t: number, controls: string[], hold = 1.6, blend = 0.5): KeyPose {
  const DEMO_POSES = tourPoses(controls);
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
