"""Per-frame truth of a trial for the issue-24 scripts in results/hard (`m2v eval` is
the reference scorer; these scripts need the truth frame by frame, which eval does not
print): the gesture of ROOT's transcription (`start end gesture`, 1-based inclusive
source frames, as crates/data/src/formats.rs reads them) at each 0-based source frame,
IDLE outside every interval.
"""


def labels(root, trial, frames):
    seg = [l.split() for l in open(f'{root}/Suturing/transcriptions/{trial}.txt') if l.strip()]
    seg = [(int(a), int(b), g) for a, b, g, *_ in seg]
    return [next((g for a, b, g in seg if a <= f + 1 <= b), 'IDLE') for f in frames]
