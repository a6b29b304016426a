# An alias inside the list its anchor names: a cycle, which no spec can mean
version: 1
name: corpus
robots: &loop
  - *loop
