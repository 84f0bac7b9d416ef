import { describe, expect, it } from 'vitest';
import { parseCall } from '../../web/src/embed/playerjs';

describe('the embeddable player accepts only well-formed Player.js calls', () => {
  it('reads the calls of the spec, as JSON strings or objects', () => {
    expect(parseCall('{"context":"player.js","method":"play"}')).toEqual({ method: 'play', listener: null });
    expect(parseCall({ context: 'player.js', method: 'getDuration', listener: 7 })).toEqual({
      method: 'getDuration',
      listener: 7,
    });
    expect(parseCall({ context: 'player.js', method: 'setCurrentTime', value: 1.5 })).toEqual({
      method: 'setCurrentTime',
      value: 1.5,
      listener: null,
    });
    expect(parseCall({ context: 'player.js', method: 'addEventListener', value: 'ended', listener: 'a1' })).toEqual({
      method: 'addEventListener',
      value: 'ended',
      listener: 'a1',
    });
  });
  it('refuses everything else', () => {
    for (const bad of [
      'not json',
      '[]',
      null,
      42,
      { method: 'play' }, // no context
      { context: 'other', method: 'play' },
      { context: 'player.js', method: 'eval' },
      { context: 'player.js', method: 'setCurrentTime', value: 'x' },
      { context: 'player.js', method: 'setCurrentTime', value: -1 },
      { context: 'player.js', method: 'setCurrentTime', value: Number.NaN },
      { context: 'player.js', method: 'addEventListener', value: 'keydown' },
      { context: 'player.js', method: 'getDuration', listener: { id: 1 } },
      'x'.repeat(5000),
    ]) {
      expect(parseCall(bad), JSON.stringify(bad)).toBeNull();
    }
  });
});
