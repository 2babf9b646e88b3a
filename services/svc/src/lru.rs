//! A small least-recently-used cache: at most `capacity` entries, the least recently used one
//! evicted first. Entries are few (maps, guidance grids: at most tens) and each is large, so a
//! vector in recency order is all it takes (lookups are linear, with no hashing of the keys).

/// At most `capacity` entries; [`Lru::get`] and [`Lru::insert`] make an entry the most recent.
/// A capacity of 0 keeps nothing.
#[derive(Debug)]
pub struct Lru<K, V> {
    capacity: usize,
    /// Most recent last.
    entries: Vec<(K, V)>,
}

impl<K: PartialEq, V> Lru<K, V> {
    pub fn new(capacity: usize) -> Self {
        Self {
            capacity,
            entries: Vec::new(),
        }
    }

    /// The entry of `key`, made the most recent.
    pub fn get(&mut self, key: &K) -> Option<&V> {
        let i = self.entries.iter().position(|(k, _)| k == key)?;
        let e = self.entries.remove(i);
        self.entries.push(e);
        self.entries.last().map(|(_, v)| v)
    }

    /// Inserts or replaces the entry of `key` as the most recent; returns the evicted values
    /// (the replaced one, and the least recent when the cache was full).
    pub fn insert(&mut self, key: K, value: V) -> Vec<V> {
        let mut out = Vec::new();
        if let Some(i) = self.entries.iter().position(|(k, _)| k == &key) {
            out.push(self.entries.remove(i).1);
        }
        if self.capacity == 0 {
            out.push(value);
            return out;
        }
        while self.entries.len() >= self.capacity {
            out.push(self.entries.remove(0).1);
        }
        self.entries.push((key, value));
        out
    }

    /// Removes the entry of `key`.
    pub fn remove(&mut self, key: &K) -> Option<V> {
        let i = self.entries.iter().position(|(k, _)| k == key)?;
        Some(self.entries.remove(i).1)
    }

    /// Keeps the entries for which `keep` is true.
    pub fn retain(&mut self, mut keep: impl FnMut(&K, &V) -> bool) {
        self.entries.retain(|(k, v)| keep(k, v));
    }

    /// The value of `key` without making it the most recent.
    pub fn peek(&self, key: &K) -> Option<&V> {
        self.entries.iter().find(|(k, _)| k == key).map(|(_, v)| v)
    }

    pub fn len(&self) -> usize {
        self.entries.len()
    }

    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::Lru;

    #[test]
    fn the_least_recently_used_entry_goes_first() {
        let mut c = Lru::new(2);
        assert!(c.insert("a", 1).is_empty());
        assert!(c.insert("b", 2).is_empty());
        // Using `a` makes `b` the least recent: it is the one evicted.
        assert_eq!(c.get(&"a"), Some(&1));
        assert_eq!(c.insert("c", 3), vec![2]);
        assert_eq!(c.peek(&"b"), None);
        assert_eq!((c.peek(&"a"), c.peek(&"c")), (Some(&1), Some(&3)));
        // Replacing returns the old value and evicts nothing else.
        assert_eq!(c.insert("a", 10), vec![1]);
        assert_eq!(c.len(), 2);
        assert_eq!(c.remove(&"c"), Some(3));
        c.retain(|_, v| *v != 10);
        assert!(c.is_empty());
    }

    #[test]
    fn capacity_zero_keeps_nothing() {
        let mut c = Lru::new(0);
        assert_eq!(c.insert(1, "x"), vec!["x"]);
        assert_eq!(c.get(&1), None);
    }
}
