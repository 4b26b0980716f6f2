%YAML:1.
 o:3
 :