from sim_bridge.golden import main

raise SystemExit(main())
