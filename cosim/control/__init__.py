"""Control: avatar follower, Stanley, pure pursuit, speed law and traffic rules. Pure; imports only world."""
