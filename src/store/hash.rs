//! The content hash of everything the store writes: job keys, job results
//! and result files are named and verified by their SHA-256.

/// SHA-256 of bytes, lower-case hex.
pub fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::Digest;
    hex::encode(sha2::Sha256::digest(bytes))
}
