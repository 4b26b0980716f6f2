%YAML:1.
----u
i
i