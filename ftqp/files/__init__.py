"""Files and folders every floor above ``ftqp/model`` uses: where the shipped configs and robots
are (:mod:`~ftqp.files.shipped`), strict JSON (:mod:`~ftqp.files.strictjson`), run folders written
through a staging folder (:mod:`~ftqp.files.outdir`) and progress display (:mod:`~ftqp.files.progress`)."""
