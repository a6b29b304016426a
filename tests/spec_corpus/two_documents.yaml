version: 1
name: a
---
version: 1
name: b
