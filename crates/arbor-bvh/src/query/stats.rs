/// Counts of the work a query did: the statistics sink of [`super::Query`]. Queries given
/// none compile the counting away.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct TraversalStats {
    pub box_tests: u64,
    pub prim_tests: u64,
}

impl std::ops::AddAssign for TraversalStats {
    fn add_assign(&mut self, o: Self) {
        self.box_tests += o.box_tests;
        self.prim_tests += o.prim_tests;
    }
}
