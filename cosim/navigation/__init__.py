"""Navigation: sensor models, state estimation (EKF/UKF), grid sensors, energy speed cap. Pure; imports only world."""
