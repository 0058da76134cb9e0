from diffusebot_cli.cli import main

main()
