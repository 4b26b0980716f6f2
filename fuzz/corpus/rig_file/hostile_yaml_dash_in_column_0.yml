%YAML:1.0
---
a: 1
-x
