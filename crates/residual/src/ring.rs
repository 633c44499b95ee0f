//! A fixed-capacity FIFO ring. All storage is allocated in [`FixedRing::new`];
//! pushing and popping never allocate, which is what lets the live pipeline
//! run for hours without touching the allocator.

#[derive(Debug, Clone)]
pub(crate) struct FixedRing<T> {
    slots: Vec<T>,
    head: usize,
    len: usize,
}

impl<T: Copy> FixedRing<T> {
    /// A ring holding up to `capacity` items (at least one), pre-filled with
    /// `filler` so that no slot is ever uninitialised.
    pub(crate) fn new(capacity: usize, filler: T) -> Self {
        Self {
            slots: vec![filler; capacity.max(1)],
            head: 0,
            len: 0,
        }
    }

    #[cfg(test)]
    pub(crate) fn capacity(&self) -> usize {
        self.slots.len()
    }

    #[cfg(test)]
    pub(crate) fn len(&self) -> usize {
        self.len
    }

    pub(crate) fn is_full(&self) -> bool {
        self.len == self.slots.len()
    }

    pub(crate) fn front(&self) -> Option<&T> {
        if self.len == 0 {
            None
        } else {
            self.slots.get(self.head)
        }
    }

    pub(crate) fn pop_front(&mut self) -> Option<T> {
        let item = *self.front()?;
        self.head = (self.head + 1) % self.slots.len();
        self.len -= 1;
        Some(item)
    }

    /// Append `item`; when full, the item is handed back untouched.
    pub(crate) fn push_back(&mut self, item: T) -> Result<(), T> {
        if self.is_full() {
            return Err(item);
        }
        let tail = (self.head + self.len) % self.slots.len();
        if let Some(slot) = self.slots.get_mut(tail) {
            *slot = item;
            self.len += 1;
            Ok(())
        } else {
            Err(item)
        }
    }

    pub(crate) fn clear(&mut self) {
        self.head = 0;
        self.len = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::FixedRing;

    #[test]
    fn fifo_order_with_wraparound_and_capacity_limit() {
        let mut ring = FixedRing::new(3, 0u32);
        assert_eq!(ring.capacity(), 3);
        for round in 0..5u32 {
            assert!(ring.push_back(round * 10).is_ok());
            assert!(ring.push_back(round * 10 + 1).is_ok());
            assert_eq!(ring.pop_front(), Some(round * 10));
            assert_eq!(ring.pop_front(), Some(round * 10 + 1));
        }
        for i in 0..3 {
            assert!(ring.push_back(i).is_ok());
        }
        assert!(ring.is_full());
        assert_eq!(ring.push_back(99), Err(99));
        assert_eq!(ring.len(), 3);
        assert_eq!(ring.front(), Some(&0));
        ring.clear();
        assert_eq!(ring.pop_front(), None);
    }
}
