//! A fast hash of bytes, for grouping equal time tracks, key lists and accessors, and the full
//! comparison of the candidates it groups. Not SipHash: it only groups candidates (equal values
//! are then compared by their bits), so a multiplicative mix of 8-byte words will do.

/// The hash of `b`.
pub(crate) fn hash_bytes(b: &[u8]) -> u64 {
    const K: u64 = 0x9E37_79B9_7F4A_7C15;
    let mix = |h: u64, x: u64| (h.rotate_left(23) ^ x).wrapping_mul(K);
    let mut words = b.chunks_exact(8);
    let mut h = mix(0, b.len() as u64);
    for w in &mut words {
        h = mix(h, u64::from_le_bytes(w.try_into().unwrap()));
    }
    words.remainder().iter().fold(h, |h, &x| mix(h, x as u64))
}

/// The hash of f32 values (by their bits).
pub(crate) fn hash_f32s(v: &[f32]) -> u64 {
    hash_bytes(bytemuck::cast_slice(v))
}

/// The hash of f64 values (by their bits).
pub(crate) fn hash_f64s(v: &[f64]) -> u64 {
    hash_bytes(bytemuck::cast_slice(v))
}

/// Whether `a` and `b` hold the same values, bit for bit (NaN equals itself, −0 is not 0).
pub(crate) fn same_bits<T: bytemuck::Pod>(a: &[T], b: &[T]) -> bool {
    bytemuck::cast_slice::<T, u8>(a) == bytemuck::cast_slice::<T, u8>(b)
}
