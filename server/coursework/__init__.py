"""Course work kept off the event loop: map renders in killable worker processes with a time
limit and a bounded cache (`renders`), listings and lookups in a bounded thread pool with a
time limit (`lookups`). `CourseWork` (`work`) holds both for the app's lifetime."""
