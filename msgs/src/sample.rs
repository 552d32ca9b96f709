//! Deterministic sample values, for tests and tools.

/// A deterministic source of sample values: a counter that advances with every value drawn,
/// so that every field of a sample gets a different value.
///
/// The values are chosen to catch encoding mistakes: negative and large integers, fractional
/// floats, ASCII strings of 0 to 8 bytes (to exercise alignment padding after them), and
/// sequences of 0 to 3 elements.
#[derive(Debug, Clone)]
pub struct SampleSource {
    counter: u64,
}

impl SampleSource {
    /// A source whose values depend on `seed` (different seeds give different sequence
    /// lengths and values).
    pub fn new(seed: u64) -> Self {
        Self {
            counter: seed.wrapping_mul(1009),
        }
    }

    /// Advances the counter and returns it (never 0).
    pub fn next_index(&mut self) -> u64 {
        self.counter = self.counter.wrapping_add(1);
        if self.counter == 0 {
            self.counter = 1;
        }
        self.counter
    }

    /// A sequence length in `0..=3`, at most `bound`.
    pub fn seq_len(&mut self, bound: usize) -> usize {
        ((self.next_index() % 4) as usize).min(bound)
    }

    /// An ASCII string of 0 to 8 bytes, at most `bound`.
    pub fn bounded_string(&mut self, bound: usize) -> String {
        let n = self.next_index();
        let len = ((n % 9) as usize).min(bound);
        const ALPHABET: &[u8] = b"abcdefghijklmnopqrstuvwxyz_0123456789";
        (0..len)
            .map(|i| {
                ALPHABET[((n as usize).wrapping_mul(7).wrapping_add(i)) % ALPHABET.len()] as char
            })
            .collect()
    }
}

/// A type that can make a deterministic sample of itself. Implemented for the primitive
/// Rust types of ROS fields, `String`, `Vec<T>`, `[T; N]` and every generated message.
pub trait Sample: Sized {
    /// A sample drawn from `src`, every field filled.
    fn sample(src: &mut SampleSource) -> Self;
}

impl Sample for bool {
    fn sample(src: &mut SampleSource) -> Self {
        src.next_index() % 2 == 1
    }
}

/// Positive magnitude `base + (n * step) % span`, negated for even `n`.
fn signed(n: u64, base: i128, step: i128, span: i128) -> i128 {
    let m = base + (n as i128 * step) % span;
    if n.is_multiple_of(2) {
        -m
    } else {
        m
    }
}

impl Sample for u8 {
    fn sample(src: &mut SampleSource) -> Self {
        (src.next_index() * 37 % 250 + 3) as u8
    }
}

impl Sample for i8 {
    fn sample(src: &mut SampleSource) -> Self {
        signed(src.next_index(), 3, 13, 120) as i8
    }
}

impl Sample for u16 {
    fn sample(src: &mut SampleSource) -> Self {
        (src.next_index() * 2_711 % 60_000 + 1_000) as u16
    }
}

impl Sample for i16 {
    fn sample(src: &mut SampleSource) -> Self {
        signed(src.next_index(), 100, 1_237, 30_000) as i16
    }
}

impl Sample for u32 {
    fn sample(src: &mut SampleSource) -> Self {
        // Above i32::MAX, to catch signedness mistakes.
        4_000_000_000 - (src.next_index() * 7_919 % 1_000_000_000) as u32
    }
}

impl Sample for i32 {
    fn sample(src: &mut SampleSource) -> Self {
        signed(src.next_index(), 7, 104_729, 2_000_000_000) as i32
    }
}

impl Sample for u64 {
    fn sample(src: &mut SampleSource) -> Self {
        // Above 2^53, to catch JSON tools that go through f64.
        u64::MAX - src.next_index() * 1_000_000_007
    }
}

impl Sample for i64 {
    fn sample(src: &mut SampleSource) -> Self {
        signed(src.next_index(), 1 << 60, 1_000_000_007, 1 << 61) as i64
    }
}

impl Sample for f32 {
    fn sample(src: &mut SampleSource) -> Self {
        let n = src.next_index() as f32;
        n * -0.7 + 1.0 / (n + 3.0)
    }
}

impl Sample for f64 {
    fn sample(src: &mut SampleSource) -> Self {
        let n = src.next_index() as f64;
        n * -1.1 + 1.0 / (n + 3.0)
    }
}

impl Sample for String {
    fn sample(src: &mut SampleSource) -> Self {
        src.bounded_string(usize::MAX)
    }
}

impl<T: Sample> Sample for Vec<T> {
    fn sample(src: &mut SampleSource) -> Self {
        let n = src.seq_len(usize::MAX);
        (0..n).map(|_| T::sample(src)).collect()
    }
}

impl<T: Sample, const N: usize> Sample for [T; N] {
    fn sample(src: &mut SampleSource) -> Self {
        std::array::from_fn(|_| T::sample(src))
    }
}
