// A stimulus on the paper's 7 controls for the tests that make links of one (commands and jaw as given,
// unquantised: the core quantises them).
import { MODEL_ID, type Stimulus } from '../../web/src/app/link';

export function paperStimulus(commands: Float64Array, jaw: Float64Array, more: Partial<Stimulus> = {}): Stimulus {
  return {
    model: { id: MODEL_ID, version: '0.1.0' },
    rateHz: 60,
    muscles: 'paper',
    commands,
    jaw,
    commandScale: 1,
    view: { mode: 'face' },
    manipulation: { amplitude: 1, timeScale: 1, frameRange: null, lowpassHz: null, source: '' },
    ...more,
  };
}
