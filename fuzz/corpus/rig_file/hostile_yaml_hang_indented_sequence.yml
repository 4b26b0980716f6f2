%YAML:1.0
---
   - u
i
-i
