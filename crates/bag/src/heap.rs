//! The min-heap entry both merges use (chunks in [`crate::Messages`], files in
//! [`crate::SetMessages`]): ordered by its key alone, so that
//! `BinaryHeap<Reverse<ByKey<K, V>>>` gives the smallest key first and never compares the
//! payload.

/// A key and a payload that takes no part in the order.
pub(crate) struct ByKey<K, V>(pub K, pub V);

impl<K: Ord, V> PartialEq for ByKey<K, V> {
    fn eq(&self, o: &Self) -> bool {
        self.0 == o.0
    }
}
impl<K: Ord, V> Eq for ByKey<K, V> {}
impl<K: Ord, V> PartialOrd for ByKey<K, V> {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}
impl<K: Ord, V> Ord for ByKey<K, V> {
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        self.0.cmp(&o.0)
    }
}

#[cfg(test)]
mod tests {
    use super::ByKey;
    use std::cmp::Reverse;
    use std::collections::BinaryHeap;

    #[test]
    fn smallest_key_first_payload_ignored() {
        let mut h = BinaryHeap::new();
        for (k, v) in [((3, 0), "c"), ((1, 1), "b"), ((1, 0), "a"), ((2, 0), "x")] {
            h.push(Reverse(ByKey(k, v)));
        }
        let order: Vec<&str> =
            std::iter::from_fn(|| h.pop().map(|Reverse(ByKey(_, v))| v)).collect();
        assert_eq!(order, ["a", "b", "x", "c"]);
    }
}
