mod support;
#[test] fn placeholder(){ let _ = support::repo_root(); }
