version: 1
name: corpus
robots: *robots
