from bb_usd.authoring.library import main

main()
